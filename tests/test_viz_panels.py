"""twin/viz/panels.py: the peak, centroid and search window are where the perception says, titles are
drawn, and the log's values change colour when the ball is lost or the filter coasts."""
import numpy as np
import pytest

from controller.params import PerceptionParams
from controller.perception import detect
from twin.viz.panels import (
    COASTING,
    FRAME_SCALE,
    LOST,
    PEAK_COLOR,
    SEEN,
    TITLE_BG,
    TITLE_HEIGHT_PX,
    WINDOW_COLOR,
    ball_states,
    camera_panel,
    draw_timeline,
    frame_marks,
    log_lines,
    log_panel,
    mask_panel,
    title_bar,
)

ROW = {"frame": 3, "t_s": 0.3, "duty_left": 0.5, "duty_right": 1.0, "visible": 1, "coasting": 0,
       "kalman_on": 1, "kf_range_m": 0.7, "kf_angle_deg": -3.0, "kf_sigma_range_m": 0.05,
       "kf_sigma_angle_deg": 1.0, "range_m": 0.72, "angle_deg": -3.5, "area_px": 20, "peak_score": 0.8,
       "true_range_m": 0.69, "true_angle_deg": -2.9}


def _frame():
    frame = np.full((60, 80, 3), 90, np.uint8)
    frame[20:26, 50:56] = (255, 255, 0)  # a 6x6 yellow ball, centre (52.5, 22.5)
    frame[21, 53] = (255, 255, 0)
    return frame


def test_marks_are_the_perceptions_peak_centroid_and_radius():
    perception = PerceptionParams()
    frame = _frame()
    marks = frame_marks(frame, perception)
    detection = detect(frame, perception, with_mask=True)
    assert np.array_equal(marks.mask, detection.mask)
    assert marks.centroid_px == pytest.approx((52.5, 22.5))
    assert 50 <= marks.peak_px[0] < 56 and 20 <= marks.peak_px[1] < 26
    assert marks.radius_px == pytest.approx(0.15 * (80 + 60) / 2)  # Eq. 11: R_s = 10.5 px at 80x60
    blank = frame_marks(np.full((60, 80, 3), 90, np.uint8), perception)
    assert blank.peak_px is None and blank.centroid_px is None


def test_camera_panel_marks_the_peak_and_mask_panel_draws_the_window():
    marks = frame_marks(_frame(), PerceptionParams())
    camera = camera_panel(_frame(), marks)
    assert camera.shape == (60 * FRAME_SCALE, 80 * FRAME_SCALE, 3)
    red = np.all(np.abs(camera.astype(int) - PEAK_COLOR) < 40, axis=2)
    rows, cols = np.nonzero(red)
    x, y = (marks.peak_px[0] + 0.5) * FRAME_SCALE, (marks.peak_px[1] + 0.5) * FRAME_SCALE
    assert len(rows) > 10 and abs(cols.mean() - x) < 3 and abs(rows.mean() - y) < 3
    mask = mask_panel(_frame(), marks)
    white = np.all(mask >= WINDOW_COLOR[0] - 40, axis=2)
    rows, cols = np.nonzero(white)
    radius = np.hypot(cols - x, rows - y)
    assert len(radius) > 100 and np.median(radius) == pytest.approx(marks.radius_px * FRAME_SCALE, abs=2)
    assert (np.abs(mask.astype(int) - (255, 220, 0)).sum(axis=2) < 30).sum() > 300  # the mask's pixels, yellow


def test_title_bar_has_text():
    bar = title_bar("Car's camera", 320)
    assert bar.shape == (TITLE_HEIGHT_PX, 320, 3)
    text = np.any(np.abs(bar.astype(int) - TITLE_BG) > 60, axis=2)
    assert text[:, :150].sum() > 100 and text[:, 200:].sum() == 0  # the words, from the left


def _color_pixels(image, color):
    return int((np.abs(image.astype(int) - color).sum(axis=2) < 30).sum())


def test_log_colours_say_lost_and_coasting():
    seen = {line.label: line.color for line in log_lines(ROW, 10.0)}
    lost = dict(ROW, visible=0, coasting=0, kalman_on=0)
    coasting = dict(ROW, visible=0, coasting=1)
    assert seen["ball"] == SEEN and LOST not in seen.values() and COASTING not in seen.values()
    assert {line.label: line.color for line in log_lines(lost, 10.0)}["ball"] == LOST
    coast_colors = [line.color for line in log_lines(coasting, 10.0)]
    assert coast_colors.count(COASTING) >= 3  # the filter's state, estimate and 2 sigma
    panels = {name: log_panel((420, 640), log_lines(row, 10.0), [("duty left", 0.5)], [], 0.3)
              for name, row in (("seen", ROW), ("lost", lost), ("coasting", coasting))}
    assert _color_pixels(panels["seen"], LOST) == 0 and _color_pixels(panels["lost"], LOST) > 200
    assert _color_pixels(panels["coasting"], COASTING) > 200 > _color_pixels(panels["seen"], COASTING)


def test_timeline_colours_each_frame_and_moves_its_cursor():
    t = np.arange(10) * 0.5
    states = ball_states(np.r_[np.ones(4, bool), np.zeros(6, bool)], np.r_[np.zeros(4, bool), np.ones(3, bool),
                                                                           np.zeros(3, bool)])
    assert list(states) == [0] * 4 + [1] * 3 + [2] * 3
    strips = []
    for now in (0.5, 4.0):
        panel = np.zeros((60, 400, 3), np.uint8)
        draw_timeline(panel, 10, t, states, now, "key")
        strips.append(panel[12:22])
    for strip in strips:
        assert _color_pixels(strip, SEEN) > 0 and _color_pixels(strip, COASTING) > 0 and _color_pixels(strip, LOST) > 0
    cursor = [int(np.nonzero(np.all(s == 255, axis=2).any(axis=0))[0].mean()) for s in strips]
    assert cursor[0] < 100 < 300 < cursor[1]
