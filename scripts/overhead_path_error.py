"""The leader path rebuilt from a run's log (calibration.leader_path) against the overhead video's truck track.

    .venv/bin/python scripts/overhead_path_error.py RUN_DIR OVERHEAD_TRACK.csv OFFSET_S [PARAMS.toml]

RUN_DIR's duties are replayed on the twin (calibration.replay_duties) for the follower's pose, on the
[twin] physics of PARAMS.toml (default: calibration/twin_runs2019.toml, as `twin reenact` uses for the
2019 runs); its logged range and angle put the ball on the floor, and the path is moved rigidly onto the
video by the follower's track (calibration.overhead.path_error). Prints the error of the whole path and of
its seen part.
"""
from __future__ import annotations

import sys

import numpy as np

from twin.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from calibration import overhead as ov  # noqa: E402
from calibration.leader_path import reconstruct  # noqa: E402
from calibration.reenact import RUNS2019_PHYSICS  # noqa: E402
from calibration.replay_duties import drive_logged_duties  # noqa: E402
from controller.runlog import load_run  # noqa: E402
from twin.physics_params import load_physics  # noqa: E402


def main(argv: list[str]) -> int:
    run_dir, track_csv, offset = argv[0], argv[1], float(argv[2])
    physics = load_physics(argv[3] if len(argv) > 3 else RUNS2019_PHYSICS)
    log = load_run(run_dir).log
    t_s = np.asarray(log["t_s"], float)
    drive = drive_logged_duties(t_s, log["duty_left"], log["duty_right"], physics=physics)
    range_m, angle_deg = np.asarray(log["range_m"], float), np.asarray(log["angle_deg"], float)
    path = reconstruct(t_s, drive.camera_x_m, drive.camera_y_m, drive.yaw_deg, log["visible"], range_m, angle_deg,
                       0.0)  # ball_ahead 0: the video tracks the ball itself
    tracks = ov.read_table(track_csv, ov.TRACK_COLUMNS)
    follower = np.column_stack([drive.x_m, drive.y_m])
    ball = np.column_stack([path.x_m, path.y_m])
    whole = ov.path_error(tracks, offset, t_s, follower, path.t_s, ball)
    seen_part = ov.path_error(tracks, offset, t_s, follower, path.t_s[path.seen], ball[path.seen])
    print(f"follower (twin replay vs video) after the best rigid move: RMS {100 * whole.anchor_rms_m:.1f} cm; "
          f"twin yaw {drive.yaw_deg[0]:.0f} -> {drive.yaw_deg[-1]:.0f} deg")
    print(f"truck path vs video: RMS {100 * whole.rms_m:.1f} cm, max {100 * whole.max_m:.1f} cm over {whole.points} "
          f"frames; seen part RMS {100 * seen_part.rms_m:.1f} cm over {seen_part.points}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
