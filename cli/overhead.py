"""``twin overhead-track VIDEO --calib data/overhead/RUN.toml --out DIR``: floor tracks from an overhead video.

Writes ``overhead_track.csv`` (columns :data:`calibration.overhead.tracks.TRACK_COLUMNS`), ``overhead_pixels.csv``
(the detections in pixels, :data:`calibration.overhead.tracks.PIXEL_COLUMNS`) and ``overhead_track.png``.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported by the handlers: ``twin --help`` reads this module
    import numpy as np

    from calibration.overhead import tracks as overhead


def _print_alignment(log: Path, tracks: np.ndarray, calibration: overhead.RunCalibration) -> None:
    """The offset of video time over the log's ``time_s``: the follower's start, then the range match."""
    import numpy as np

    from calibration.overhead import tracks as overhead
    from controller.runlog import project_columns
    from controller.telemetry import read_telemetry

    columns, _ = project_columns(read_telemetry(log))
    missing = [name for name in ("t_s", "range_m") if name not in columns]
    if missing:
        raise ValueError(f"{log}: no column {missing[0]!r} (the 2019 car's log or this project's telemetry.csv)")
    range_m = np.where(columns["range_m"] > 0, columns["range_m"], np.nan)  # inf or 0: not seen
    start_s = overhead.start_of_motion_s(tracks[:, 0], tracks[:, 4], tracks[:, 5], calibration.still_until_s)
    match = overhead.align_by_range(tracks, columns["t_s"], range_m, start_s)
    print(f"the follower starts moving at video {start_s:.2f} s (the log starts with it, at full throttle)")
    print(f"video t = log time_s + {match.offset_s:.2f} s (offsets within 10 % of the best: a {match.spread_s:.2f} s "
          f"span); follower-to-ball distance minus logged range: mean {100 * match.bias_m:+.1f} cm, "
          f"scatter {100 * match.rms_m:.1f} cm over {match.frames} frames")


def _overhead_track(args: argparse.Namespace) -> int:
    import numpy as np

    from calibration.overhead import track_plot
    from calibration.overhead import tracks as overhead

    if not args.video.is_file():
        raise ValueError(f"{args.video}: no such video file")
    calibration = overhead.load_calibration(args.calib)
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out}: exists and is not a folder")
    args.out.mkdir(parents=True, exist_ok=True)
    pixels = overhead.track_pixels(args.video, calibration)
    tracks = overhead.floor_tracks(pixels, calibration.camera, calibration.ball_height_m)
    overhead.write_table(args.out / "overhead_pixels.csv", overhead.PIXEL_COLUMNS, pixels)
    csv_path = overhead.write_table(args.out / "overhead_track.csv", overhead.TRACK_COLUMNS, tracks)
    png_path = track_plot.plot_tracks(args.out / "overhead_track.png", tracks, f"{calibration.name}: {args.video.name}")
    if args.log is not None:
        _print_alignment(args.log, tracks, calibration)
    seen_truck, seen_follower = (float(np.mean(tracks[:, k] > 0)) for k in (3, 6))
    print(f"the ball's centre {100 * calibration.ball_height_m:.1f} cm above the floor (its plane for the truck)")
    print(f"{len(tracks)} frames; truck seen in {100 * seen_truck:.0f} %, follower in {100 * seen_follower:.0f} %")
    print(f"wrote {csv_path} and {png_path}")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``overhead-track`` to the ``twin`` subparsers."""
    cmd = subparsers.add_parser("overhead-track",
                                help="floor tracks (m) of the truck and the follower from an overhead video")
    cmd.add_argument("video", type=Path, help="the run's overhead.mp4")
    cmd.add_argument("--calib", type=Path, required=True, help="the run's data/overhead/RUN.toml")
    cmd.add_argument("--out", type=Path, required=True, help="folder for overhead_track.csv and overhead_track.png")
    cmd.add_argument("--log", type=Path, help="the run's telemetry.csv: print the offset of video time over its time_s")
    cmd.set_defaults(handler=_overhead_track, needs_mujoco=False)
