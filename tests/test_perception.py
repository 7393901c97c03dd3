"""controller/perception.py against numbers worked by hand from the report and the plain Eq. 9-12."""
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from controller.params import PerceptionParams, preset
from controller.perception import YELLOW_SCALE, detect, score_map
from controller.reference import plain_mask, plain_score

PAPER = preset("paper").perception
FLOWN = preset("flown2019").perception


def _pixel(rgb):
    return np.array([[rgb]], dtype=np.uint8)


@pytest.mark.parametrize("rgb,expected", [
    ((255, 255, 0), 1.0),                       # the ideal yellow ball
    ((255, 0, 0), (127.5 - 255) / 255),         # red: -0.5
    ((135, 160, 13), (147.5 - 13 - 25) / 255),  # the real ball's median colour: 0.4294
    ((255, 255, 255), 0.0),                     # saturated white
    ((0, 0, 0), 0.0),
    ((255, 0, 255), -1.0),                      # (127.5 - 255 - 255)/255 = -1.5, clipped
])
def test_yellow_score_eq9(rgb, expected):
    score, scale = score_map(_pixel(rgb), "yellow")
    assert max(float(score[0, 0]) / scale, -1.0) == pytest.approx(expected)
    assert plain_score(_pixel(rgb), "yellow")[0, 0] == pytest.approx(expected)


@pytest.mark.parametrize("rgb,expected", [
    ((0, 255, 0), 1.0),                                   # 255/256 + 55/255 = 1.21, clipped
    ((0, 200, 0), 200 / 201),                              # (200 - 200)/255 = 0
    ((255, 255, 255), 255 / 766 + 55 / 255),               # white: 0.549 < p_min 0.98
    ((0, 0, 0), -200 / 255),
])
def test_green_score_eq9(rgb, expected):
    score, _ = score_map(_pixel(rgb), "green")
    assert float(score[0, 0]) == pytest.approx(expected, rel=1e-6)


def _ball_frame(cx, cy, radius, size=(60, 80), rgb=(255, 255, 0), background=(60, 60, 60)):
    h, w = size
    frame = np.empty((h, w, 3), np.uint8)
    frame[:] = background
    yy, xx = np.mgrid[0:h, 0:w]
    disk = (xx - cx) ** 2 + (yy - cy) ** 2 <= radius ** 2
    frame[disk] = rgb
    return frame, disk


def test_area_and_range_eq12_eq14():
    # 48 px of 4800 is A% = 1, which the report says is 0.59 m away.
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[20:26, 30:38] = (255, 255, 0)
    d = detect(frame, PAPER)
    assert d.visible and d.area_px == 48 and d.area_pct == pytest.approx(1.0)
    assert d.range_m == pytest.approx(0.59)
    assert d.range_sigma_m == pytest.approx(0.2 * 0.59)        # Eq. 15
    frame[20:26, 34:38] = 0                                      # 24 px: A% = 0.5 -> 0.83 m
    assert detect(frame, PAPER).range_m == pytest.approx(0.59 / math.sqrt(0.5)) == pytest.approx(0.834, abs=1e-3)


@pytest.mark.parametrize("x_px,angle", [(40, -4.45), (0, -29.2), (20, -29.2 + 25 * 0.495)])
def test_angle_eq13(x_px, angle):
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[30, x_px] = (255, 255, 0)
    d = detect(frame, PAPER)
    assert d.x_px == x_px and d.angle_deg == pytest.approx(angle)


def test_peak_below_p_min_is_not_visible_eq10():
    # (200, 200, 150): p = (200 - 150)/255 = 0.196 < 0.2; (200, 200, 148): 0.204 >= 0.2.
    frame = np.full((60, 80, 3), 40, np.uint8)
    frame[10, 10] = (200, 200, 150)
    assert not detect(frame, PAPER).visible
    frame[10, 10] = (200, 200, 148)
    assert detect(frame, PAPER).visible


def test_mask_radius_and_relative_threshold_eq11():
    # R_s = 0.15 (80 + 60)/2 = 10.5 px. A second yellow blob 12 px right of the peak is outside it.
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[30, 30] = (255, 255, 0)                  # peak p = 1
    frame[30, 40] = (255, 255, 60)                 # p = 0.765 < 0.8: below alpha_rel x peak
    frame[30, 39] = (255, 255, 40)                 # p = 0.843, 9 px away: in
    frame[30, 42] = (255, 255, 0)                  # 12 px away: out (a tie for the peak comes later in raster order)
    d = detect(frame, PAPER, with_mask=True)
    assert (d.x_px, d.y_px) == (30, 30)
    assert d.area_px == 2 and d.mask[30, 30] and d.mask[30, 39] and not d.mask[30, 42] and not d.mask[30, 40]


def test_l1_mask_is_a_diamond_and_euclidean_a_disk():
    frame = np.full((60, 80, 3), (255, 255, 0), np.uint8)
    euclid = detect(frame, dataclasses.replace(PAPER, mask_radius_frac=0.05), with_mask=True)  # R = 3.5 px
    l1 = detect(frame, dataclasses.replace(PAPER, mask_radius_frac=0.05, mask_metric="l1"), with_mask=True)
    # The peak of an all-yellow frame is pixel (0, 0): a quarter disk / quarter diamond of radius 3.5.
    assert euclid.area_px == sum(1 for x in range(4) for y in range(4) if x * x + y * y < 3.5 ** 2)
    assert l1.area_px == sum(1 for x in range(4) for y in range(4) if x + y < 3.5)


def test_centroid_position_of_a_disk():
    frame, disk = _ball_frame(52.0, 22.0, 4)
    d = detect(frame, FLOWN)
    assert d.area_px == disk.sum()
    assert (d.x_px, d.y_px) == (52.0, 22.0)
    assert d.angle_deg == pytest.approx(0.49489 * 100 * 52 / 80 - 29.1764)


def test_flown_minimum_area_is_a_tenth_of_a_percent():
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[30, 30:34] = (255, 255, 0)               # 4 px = 0.083 %: below 0.1 %
    assert not detect(frame, FLOWN).visible
    frame[30, 34] = (255, 255, 0)                  # 5 px = 0.104 %
    assert detect(frame, FLOWN).visible


@pytest.mark.parametrize("frame", [
    np.zeros((60, 80, 3), np.uint8),
    np.full((60, 80, 3), 255, np.uint8),
    np.full((60, 80, 3), (255, 255, 255), np.uint8),
    np.full((120, 160, 3), (0, 255, 255), np.uint8),
])
@pytest.mark.parametrize("color", ["yellow", "green"])
def test_black_white_saturated_frames_are_not_visible_and_finite(frame, color):
    d = detect(frame, dataclasses.replace(PAPER, color=color))
    assert not d.visible
    assert all(math.isfinite(v) for v in (d.x_px, d.y_px, d.area_pct, d.angle_deg, d.range_m, d.range_sigma_m))


@pytest.mark.parametrize("bad", [
    np.zeros((60, 80), np.uint8), np.zeros((60, 80, 4), np.uint8), np.zeros((60, 80, 3), np.float32),
    np.zeros((0, 80, 3), np.uint8), [[[0, 0, 0]]],
])
def test_bad_frames_raise_value_error(bad):
    with pytest.raises(ValueError, match="frame"):
        detect(bad)


@pytest.mark.parametrize("size", [(60, 80), (120, 160), (240, 320), (1, 1), (3, 500)])
def test_any_frame_size(size):
    h, w = size
    frame, disk = _ball_frame(w * 0.7, h * 0.4, max(1, min(h, w) // 10), size=size)
    d = detect(frame, PAPER, with_mask=True)
    assert d.visible and d.mask.shape == (h, w)
    assert np.array_equal(d.mask, plain_mask(frame, PAPER)[1])


COLOR_FRAMES = arrays(np.uint8, st.tuples(st.integers(1, 24), st.integers(1, 32), st.just(3)))
PERCEPTION = st.builds(
    PerceptionParams,
    color=st.sampled_from(["yellow", "green"]),
    p_min_yellow=st.floats(0.01, 1.0), p_min_green=st.floats(0.01, 1.0),
    alpha_rel=st.floats(0.05, 1.0), mask_radius_frac=st.floats(0.01, 1.0),
    mask_metric=st.sampled_from(["euclidean", "l1"]), position=st.sampled_from(["peak", "centroid"]),
    min_area_pct=st.floats(0.0, 5.0),
)


@settings(max_examples=300, deadline=None)
@given(frame=COLOR_FRAMES, p=PERCEPTION)
def test_detect_matches_the_plain_transcription_on_random_frames(frame, p):
    d = detect(frame, p, with_mask=True)
    assert all(math.isfinite(v) for v in (d.peak_score, d.x_px, d.y_px, d.area_pct, d.angle_deg, d.range_m))
    peak_ok, mask = plain_mask(frame, p)
    score = plain_score(frame, p.color)
    peak = score.max()
    if abs(peak - p.p_min) < 1e-6:
        return  # float32 (green) vs float64 on the p_min boundary: either answer is right
    if not peak_ok:
        assert not d.visible and not d.mask.any()
        return
    # Pixels exactly on the alpha_rel x peak boundary may round either way.
    clear = np.abs(score - p.alpha_rel * peak) > 1e-6
    assert np.array_equal(d.mask[clear], mask[clear])
    if d.visible:
        assert d.area_pct >= p.min_area_pct and d.range_m > 0


def test_yellow_integer_scale_is_exact():
    rng = np.random.default_rng(7)
    frame = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
    score, scale = score_map(frame, "yellow")
    assert scale == YELLOW_SCALE
    assert np.array_equal(np.maximum(score / scale, -1.0), plain_score(frame, "yellow"))
