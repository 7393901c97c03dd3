"""calibration/ball_disc.py: the ball's range from its disc at half the peak, whatever the blur."""
import math

import cv2
import numpy as np
import pytest

from calibration.ball_disc import RangeScale, disc_range_m, focal_px, range_scale, sphere_range_m
from controller.params import preset
from controller.perception import detect
from controller.runlog import load_run

PAPER = preset("paper").perception
FLOWN = preset("flown2019").perception


def ball_frame(center_px: tuple[float, float], diameter_px: float, blur_px: float) -> np.ndarray:
    """A uniform yellow disc on grey, drawn 8x finer and binned to 80x60 as a sensor does, then blurred."""
    fine = np.full((480, 640, 3), 90, np.uint8)
    cv2.circle(fine, (round(8 * center_px[0]), round(8 * center_px[1])), round(4 * diameter_px),
               (200, 220, 20), -1, lineType=cv2.LINE_AA)
    frame = cv2.resize(fine, (80, 60), interpolation=cv2.INTER_AREA)
    return cv2.GaussianBlur(frame, (0, 0), blur_px) if blur_px > 0 else frame


def test_the_focal_length_and_a_sphere_by_hand():
    # Eq. 13's 0.495 deg per % of the width: 49.5 deg across 80 px, f = 40 / tan(24.75 deg) = 86.75 px
    assert focal_px(80, PAPER) == pytest.approx(40 / math.tan(math.radians(24.75)))
    # an 8 px disc: half-angle atan(4 / 86.75); the 7 cm ball is then 0.035 / sin(2.640 deg) = 0.760 m away
    assert sphere_range_m(8.0, focal_px(80, PAPER), 0.07) == pytest.approx(0.7600, abs=5e-4)


def test_the_half_peak_disc_reads_the_balls_range_whatever_the_blur_where_eq_11s_mask_shrinks():
    truth_m = sphere_range_m(9.0, focal_px(80, PAPER), 0.07)
    areas = {}
    for blur_px in (0.0, 0.8, 1.2):
        frame = ball_frame((40.3, 30.6), 9.0, blur_px)
        assert disc_range_m(frame, PAPER) == pytest.approx(truth_m, rel=0.03)
        assert disc_range_m(frame, FLOWN) == pytest.approx(truth_m, rel=0.03)  # the flown car's window: the same disc
        areas[blur_px] = detect(frame, PAPER).area_px
    # the report's mask (0.8 of the peak) keeps less of the disc the more it is blurred: 60, 43, 37 px
    assert areas[0.0] > 1.3 * areas[0.8] > 1.3 * 1.1 * areas[1.2]


def test_a_ball_cut_by_the_frames_edge_or_too_dim_has_no_disc_range():
    assert math.isnan(disc_range_m(ball_frame((2.0, 30.0), 9.0, 0.8), PAPER))
    assert math.isnan(disc_range_m(np.full((60, 80, 3), 90, np.uint8), PAPER))


def test_the_2019_runs_logged_range_reads_short_of_the_balls_disc(real_runs):
    # measured 2026-12-15: 1.164 (65 frames) and 1.126 (47 frames): the car's looser mask (0.7 of the peak)
    # with the report's disc constant
    for name, frames in (("leftTurnKalman", 65), ("sporadicObscurationNoKalman", 47)):
        run = load_run(real_runs / name)
        scale = range_scale(run.camera, np.asarray(run.log["range_m"], float), FLOWN)
        assert scale.source == "frames" and scale.frames == frames and 1.08 <= scale.scale <= 1.22


def test_too_few_frames_give_no_scale():
    frames = [ball_frame((40.0, 30.0), 9.0, 0.8)] * 3
    assert range_scale(frames, np.full(3, 0.7), PAPER) == RangeScale(1.0, 3, "few frames")
