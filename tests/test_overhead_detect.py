"""calibration/overhead/detection.py on crops of the 2019 overhead videos
(96 x 96 px, centres and sizes checked by eye)."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from calibration.overhead import detection as detect

CROPS = Path(__file__).parent / "data" / "overhead"

# (file, ball centre u, v in the crop, diameter in px), read off the crops magnified 3x:
# the over-exposed ball of leftTurnKalman frame 0 (white core, yellow rim), the ball of 30sCircle frame 420
# in the sun (yellow-green), the far ball of sporadicObscurationNoKalman frame 0 against the dark couch shadow.
BALLS = [("ball_leftturn_f0.png", 48, 48, 33), ("ball_circle_f420.png", 48, 48, 58),
         ("ball_sporadic_f0.png", 48, 48, 28)]


@pytest.mark.parametrize("name, u_px, v_px, diameter_px", BALLS)
def test_ball_found_at_its_place_and_size(name, u_px, v_px, diameter_px):
    crop = cv2.imread(str(CROPS / name))
    blobs = detect.ball_candidates(crop, np.ones(crop.shape[:2], bool))
    best = max(blobs, key=lambda b: b.size_px)
    assert np.hypot(best.u_px - u_px, best.v_px - v_px) < 3.0
    assert best.size_px == pytest.approx(diameter_px, rel=0.15)
    assert best.confidence > 0.7


def test_tracker_keeps_the_ball_and_ignores_a_far_blob():
    tracker = detect.Tracker((100.0, 100.0), gate_px=20.0, size_px=30.0)
    near, far = detect.Blob(104, 101, 31, 116, 0.8), detect.Blob(300, 100, 30, 115, 1.0)
    assert tracker.update([far, near]) is near
    small = detect.Blob(106, 102, 8, 106, 1.0)  # a speck of the right colour, a quarter of the ball's size
    assert tracker.update([small]) is None
    assert tracker.missed == 1


def test_unreadable_video_is_a_value_error(tmp_path):
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"not a video")
    with pytest.raises(ValueError, match="broken.mp4"):
        list(detect.read_frames(bad))
