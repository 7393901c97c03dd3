"""calibration/runs/ball_disc.py: the ball's range from its disc at half the peak, whatever the blur."""
import math

import cv2
import numpy as np
import pytest

from calibration.runs.ball_disc import RangeScale, disc_range_m, range_scale, sphere_range_m
from calibration.runs.odometry import CameraGeometry
from controller.params import preset
from controller.perception import detect
from controller.runlog import load_run

PAPER = preset("paper").perception
FLOWN = preset("flown2019").perception
FOCAL_PX = 80 / (math.tan(math.radians(20.3)) + math.tan(math.radians(29.2)))
"""Eq. 13's image spans -29.2 to +20.3 deg (paper): a pinhole of 86.12 px, its axis 48.14 px from the left."""
AXIS_PX = (FOCAL_PX * math.tan(math.radians(29.2)), 30.0)


def ball_frame(center_px: tuple[float, float], diameter_px: float, blur_px: float,
               background: int | tuple[int, int, int] = 90) -> np.ndarray:
    """A uniform yellow disc centred at ``center_px`` (column, row; a pixel's centre at its index) on a flat
    background, drawn 8x finer and binned to 80x60 as a sensor does, then blurred."""
    fine = np.empty((480, 640, 3), np.uint8)
    fine[:] = background
    cv2.circle(fine, (round(8 * center_px[0] + 4), round(8 * center_px[1] + 4)), round(4 * diameter_px),
               (200, 220, 20), -1, lineType=cv2.LINE_AA)
    frame = cv2.resize(fine, (80, 60), interpolation=cv2.INTER_AREA)
    return cv2.GaussianBlur(frame, (0, 0), blur_px) if blur_px > 0 else frame


def score_of(frame: np.ndarray, row_col: tuple[int, int]) -> float:
    r, g, b = (int(v) for v in frame[row_col])
    return (r + g) - 2 * b - 2 * abs(r - g)


def test_the_focal_length_and_a_sphere_by_hand():
    assert CameraGeometry.from_perception(PAPER).focal_px == pytest.approx(FOCAL_PX) == pytest.approx(86.13, abs=0.01)
    # an 8 px disc: half-angle atan(4 / 86.13); the 7 cm ball is then 0.035 / sin(2.659 deg) = 0.7545 m away
    assert sphere_range_m(8.0, FOCAL_PX, 0.07) == pytest.approx(0.7545, abs=5e-4)


def _on_axis(diameter_px: float, blur_px: float, background: int = 90) -> np.ndarray:
    return ball_frame((AXIS_PX[0] - 0.5, AXIS_PX[1] - 0.5), diameter_px, blur_px, background)


def test_the_disc_reads_the_balls_range_whatever_the_blur_where_eq_11s_mask_shrinks():
    truth_m = sphere_range_m(9.0, FOCAL_PX, 0.07)
    areas = {}
    for blur_px in (0.0, 0.8, 1.2):
        frame = _on_axis(9.0, blur_px)
        assert disc_range_m(frame, PAPER) == pytest.approx(truth_m, rel=0.04)  # 0.989, 0.997, 1.030
        assert disc_range_m(frame, FLOWN) == pytest.approx(truth_m, rel=0.04)
        areas[blur_px] = detect(frame, PAPER).area_px
    # the report's mask (0.8 of the peak) keeps less of the disc the more it is blurred: 56, 47, 34 px
    assert areas[0.0] > areas[0.8] > areas[1.2] and areas[0.0] > 1.5 * areas[1.2]


def test_a_near_ball_is_not_cut_by_eq_11s_window():
    # an 18 px disc (0.34 m): wider than the flown car's L1 window of 10.5 px about the peak
    truth_m = sphere_range_m(18.0, FOCAL_PX, 0.07)
    assert disc_range_m(_on_axis(18.0, 0.8), FLOWN) == pytest.approx(truth_m, rel=0.03)
    assert detect(_on_axis(18.0, 0.8), FLOWN).range_m > 1.1 * truth_m  # Eq. 11's window caps the car's area


def test_the_discs_edge_is_half_way_from_its_background():
    # a floor whose yellow score is -0.12 of the ball's (bluish grey): half the peak would cut the blurred edge
    # higher than on a grey floor; half way from the background cuts it alike
    bluish = _on_axis(9.0, 1.2, background=(90, 90, 110))
    assert score_of(bluish, (2, 2)) < -0.1 * score_of(bluish, (29, 47))
    assert disc_range_m(bluish, PAPER) == pytest.approx(disc_range_m(_on_axis(9.0, 1.2), PAPER), rel=0.01)


def test_off_the_axis_the_disc_grows_by_one_over_cos_cubed():
    # the same ball 25 deg to the left: its image is 1 / cos^3(25 deg) = 1.343 x larger in area (here drawn so)
    left_px = AXIS_PX[0] - FOCAL_PX * math.tan(math.radians(25.0))
    frame = ball_frame((left_px - 0.5, AXIS_PX[1] - 0.5), 9.0 / math.cos(math.radians(25.0)) ** 1.5, 0.8)
    assert disc_range_m(frame, PAPER) == pytest.approx(sphere_range_m(9.0, FOCAL_PX, 0.07), rel=0.03)


def test_a_ball_cut_by_the_frames_edge_or_too_dim_has_no_disc_range():
    assert math.isnan(disc_range_m(ball_frame((2.0, 30.0), 9.0, 0.8), PAPER))  # cut by the frame's edge
    assert math.isnan(disc_range_m(np.full((60, 80, 3), 90, np.uint8), PAPER))


def test_the_2019_runs_logged_range_reads_short_of_the_balls_disc(real_runs):
    # measured 2026-12-15: 1.205 (65 frames) and 1.086 (47 frames): the car's looser mask (0.7 of the peak)
    # with the report's disc constant
    for name, frames in (("leftTurnKalman", 65), ("sporadicObscurationNoKalman", 47)):
        run = load_run(real_runs / name)
        scale = range_scale(run.camera, np.asarray(run.log["range_m"], float), FLOWN)
        assert scale.source == "frames" and scale.frames == frames and 1.08 <= scale.scale <= 1.22


def test_too_few_frames_give_no_scale():
    frames = [ball_frame((40.0, 30.0), 9.0, 0.8)] * 3
    assert range_scale(frames, np.full(3, 0.7), PAPER) == RangeScale(1.0, 3, "few frames")
