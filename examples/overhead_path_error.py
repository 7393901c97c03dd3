"""The leader path ``twin reenact`` rebuilds from a run's log against the overhead video's truck track.

    .venv/bin/python examples/overhead_path_error.py RUN_DIR OVERHEAD_TRACK.csv OFFSET_S [PARAMS.toml]

The path and the follower's open-loop drive through the logged duties are ``calibration.runs.reenact``'s
(on the model's physics, or PARAMS.toml's); the path is
moved rigidly onto the video by the follower's track (``calibration.overhead.tracks.path_error``) and compared
ball to ball. Prints the error of the whole path and of its seen part.
"""
from __future__ import annotations

import sys

import numpy as np

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from calibration.overhead import tracks as ov  # noqa: E402
from calibration.runs.reenact import ball_ahead_m, prepare  # noqa: E402


def main(argv: list[str]) -> int:
    run_dir, track_csv, offset = argv[0], argv[1], float(argv[2])
    reenactment, drive = prepare(run_dir, params_file=argv[3] if len(argv) > 3 else None)
    path, t_s = reenactment.scenario.leader_path, np.asarray(reenactment.frame_times_s)
    ahead = ball_ahead_m()
    ball = np.column_stack([path.x_m + ahead * np.cos(np.radians(path.yaw_deg)),
                            path.y_m + ahead * np.sin(np.radians(path.yaw_deg))])  # the video tracks the ball
    tracks = ov.read_table(track_csv, ov.TRACK_COLUMNS)
    follower = np.column_stack([drive.x_m, drive.y_m])
    whole = ov.path_error(tracks, offset, t_s, follower, path.t_s, ball)
    seen_part = ov.path_error(tracks, offset, t_s, follower, path.t_s[path.seen], ball[path.seen])
    print(f"follower (twin replay vs video) after the best rigid move: RMS {100 * whole.anchor_rms_m:.1f} cm; "
          f"twin yaw {drive.yaw_deg[0]:.0f} -> {drive.yaw_deg[-1]:.0f} deg")
    print(f"truck path vs video: RMS {100 * whole.rms_m:.1f} cm, max {100 * whole.max_m:.1f} cm over {whole.points} "
          f"frames; seen part RMS {100 * seen_part.rms_m:.1f} cm over {seen_part.points}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
