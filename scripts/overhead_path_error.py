"""The leader path rebuilt from a run's log (calibration.leader_path) against the overhead video's truck track.

    .venv/bin/python scripts/overhead_path_error.py RUN_DIR OVERHEAD_TRACK.csv OFFSET_S

RUN_DIR's duties are replayed on the twin (calibration.replay_duties) for the follower's pose, its logged
range and angle put the ball on the floor, and the path is moved rigidly onto the video by the follower's
track (calibration.overhead.path_error). Prints the error of the whole path and of its seen part.
"""
from __future__ import annotations

import sys

import numpy as np

from twin.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from calibration import overhead as ov  # noqa: E402
from calibration.leader_path import reconstruct  # noqa: E402
from calibration.replay_duties import replay_run  # noqa: E402
from controller.telemetry import read_telemetry  # noqa: E402

CAMERA_AHEAD_M = 0.121
"""models/follower: camera ``onboard`` at x = 0.121 m of the chassis origin."""


def main(argv: list[str]) -> int:
    run_dir, track_csv, offset = argv[0], argv[1], float(argv[2])
    replay = replay_run(run_dir)
    cols, log = replay.columns, read_telemetry(f"{run_dir}/telemetry.csv")
    t_s = np.asarray(cols["t_s"], float)
    x, y, yaw = (np.asarray(cols[k], float) for k in ("twin_x_m", "twin_y_m", "twin_yaw_deg"))
    range_m, angle_deg = np.asarray(log["range_m"], float), np.asarray(log["angle_deg"], float)
    seen = np.isfinite(range_m) & (range_m > 0)
    path = reconstruct(t_s, x + CAMERA_AHEAD_M * np.cos(np.radians(yaw)), y + CAMERA_AHEAD_M * np.sin(np.radians(yaw)),
                       yaw, seen, range_m, angle_deg, 0.0)  # ball_ahead 0: the video tracks the ball itself
    tracks = ov.read_table(track_csv, ov.TRACK_COLUMNS)
    follower = np.column_stack([x, y])
    ball = np.column_stack([path.x_m, path.y_m])
    whole = ov.path_error(tracks, offset, t_s, follower, path.t_s, ball)
    seen_part = ov.path_error(tracks, offset, t_s, follower, path.t_s[path.seen], ball[path.seen])
    print(f"follower (twin replay vs video) after the best rigid move: RMS {100 * whole.anchor_rms_m:.1f} cm; "
          f"twin yaw {yaw[0]:.0f} -> {yaw[-1]:.0f} deg")
    print(f"truck path vs video: RMS {100 * whole.rms_m:.1f} cm, max {100 * whole.max_m:.1f} cm over {whole.points} "
          f"frames; seen part RMS {100 * seen_part.rms_m:.1f} cm over {seen_part.points}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
