"""`twin overhead-track` end to end on a synthetic clip filmed through a known camera."""
from __future__ import annotations

import argparse

import cv2
import numpy as np
import pytest

from calibration.overhead import tracks as ov
from cli.overhead import add_commands

CAMERA = ov.FloorCamera(focal_px=1030.0, height_m=0.65, pitch_deg=20.0)
FRAMES = 24
FPS = 20.0


def _truck_path_m(k: int) -> np.ndarray:
    return np.array([-0.4 + 0.03 * k, 2.0 + 0.01 * k])


def _write_clip(path) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, ov.IMAGE_SIZE_PX)
    for k in range(FRAMES):
        frame = np.full((720, 1280, 3), (40, 60, 90), np.uint8)  # brown floor (BGR)
        xy = _truck_path_m(k)
        centre = np.array([[xy[0], xy[1], ov.BALL_CENTER_HEIGHT_M]])
        u, v = CAMERA.project(centre)[0]
        range_m = CAMERA.range_m(centre[:, :2], ov.BALL_CENTER_HEIGHT_M)[0]
        radius_px = CAMERA.focal_px * np.tan(np.arcsin(ov.BALL_DIAMETER_M / 2 / range_m))
        cv2.circle(frame, (int(round(u)), int(round(v))), int(round(radius_px)), (120, 250, 230), -1)  # yellow ball
        fu, fv = CAMERA.project([[0.6 - 0.02 * k, 1.2, 0.04]])[0]
        cv2.rectangle(frame, (int(fu) - 60, int(fv) - 25), (int(fu) + 60, int(fv) + 25), (20, 20, 20), -1)
        writer.write(frame)
    writer.release()


def _run(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="twin")
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(argv))
    return args.handler(args)


def test_overhead_track_recovers_the_truck_on_the_floor(tmp_path, capsys):
    clip = tmp_path / "clip.avi"
    _write_clip(clip)
    start_u, start_v = CAMERA.project([[*_truck_path_m(0), ov.BALL_CENTER_HEIGHT_M]])[0]
    fol_u, fol_v = CAMERA.project([[0.6, 1.2, 0.04]])[0]
    calib = tmp_path / "run.toml"
    calib.write_text(f"""name = "synthetic"
[camera]
focal_px = {CAMERA.focal_px}
height_m = {CAMERA.height_m}
pitch_deg = {CAMERA.pitch_deg}
[labels]
floor_polygon_px = [[0, 0], [1280, 0], [1280, 720], [0, 720]]
ball_start_px = [{start_u:.1f}, {start_v:.1f}]
ball_start_diameter_px = 30
follower_start_px = [{fol_u:.1f}, {fol_v:.1f}]
""", encoding="utf-8")
    out = tmp_path / "out"
    assert _run("overhead-track", str(clip), "--calib", str(calib), "--out", str(out)) == 0
    tracks = ov.read_table(out / "overhead_track.csv", ov.TRACK_COLUMNS)
    assert len(tracks) == FRAMES and (out / "overhead_track.png").stat().st_size > 10_000
    truth = np.array([_truck_path_m(k) for k in range(FRAMES)])
    seen = tracks[:, 3] > 0
    assert seen.mean() > 0.9
    assert np.max(np.hypot(*(tracks[seen, 1:3] - truth[seen]).T)) < 0.02  # 2 cm at 2 m
    assert "truck seen in" in capsys.readouterr().out


def test_missing_video_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="no such video file"):
        _run("overhead-track", str(tmp_path / "none.mp4"), "--calib", "x.toml", "--out", str(tmp_path))
