"""twin/viz/plots.py: the figure's series through matplotlib's objects, and by pixels what a reader
relies on: the 2-sigma band is filled, the blind spans are shaded."""
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb

from twin.run_summary import blind_spans
from twin.viz.plots import BLIND_COLOR, FILTER_COLOR, fig5_figure, range_angle_figure


def _cols(n=50, with_truth=True, kalman=True):
    t = np.arange(n) * 0.1
    visible = np.ones(n, bool)
    visible[10:15] = False
    visible[40:] = False
    cols = {
        "t_s": t, "visible": visible, "range_m": np.where(visible, 0.7, 0.0),
        "angle_deg": np.where(visible, -3.0, 0.0), "kf_range_m": np.full(n, 0.68),
        "kf_angle_deg": np.full(n, -2.5), "kf_sigma_range_m": np.full(n, 0.05),
        "kf_sigma_angle_deg": np.full(n, 1.0), "kalman_on": np.full(n, kalman),
        "sheet_raised": np.r_[np.zeros(10, bool), np.ones(5, bool), np.zeros(n - 15, bool)],
    }
    if with_truth:
        cols["true_range_m"] = np.full(n, 0.66)
        cols["true_angle_deg"] = np.full(n, -2.0)
    return cols


def test_blind_spans_end_at_the_next_frame():
    cols = _cols()
    assert blind_spans(cols["t_s"], cols["visible"]) == [(1.0, 1.5), (4.0, 4.9)]
    assert blind_spans(np.arange(3.0), np.ones(3, bool)) == []


def test_range_angle_figure_has_every_series():
    fig = range_angle_figure(_cols(), desired_range_m=0.45, title="circle")
    ax_range, ax_angle = fig.axes
    assert ax_range.get_ylabel() == "range (m)" and ax_angle.get_ylabel() == "angle (deg)"
    assert ax_angle.get_xlabel() == "time (s)"
    for ax, truth, target in ((ax_range, 0.66, 0.45), (ax_angle, -2.0, 0.0)):
        lines = {line.get_label(): line for line in ax.get_lines()}
        assert {"measured (the filter took it)", "true", "desired", "filter"} <= set(lines)
        measured = lines["measured (the filter took it)"]
        assert measured.get_marker() == "o" and len(measured.get_xdata()) == 35  # visible frames only
        assert lines["true"].get_ydata()[0] == truth and lines["desired"].get_ydata()[0] == target
        bands = [c for c in ax.collections if c.get_label() == "filter 2 sigma"]
        assert len(bands) == 1
        low, high = bands[0].get_paths()[0].vertices[:, 1].min(), bands[0].get_paths()[0].vertices[:, 1].max()
        kf = 0.68 if ax is ax_range else -2.5
        sigma = 0.05 if ax is ax_range else 1.0
        assert (low, high) == pytest.approx((kf - 2 * sigma, kf + 2 * sigma))
        labels = [p.get_label() for p in ax.patches]
        assert labels.count("ball not seen") == 1 and labels.count("sheet raised") == 1
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "ball not seen" in legend and "filter 2 sigma" in legend
    assert fig.get_suptitle() == "circle"


def test_filter_off_draws_hollow_points_and_a_dashed_estimate():
    ax = range_angle_figure(_cols(kalman=False), 0.45).axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert lines["measured (steered on it raw)"].get_markerfacecolor() == "none"
    assert lines["filter (off: not steering)"].get_linestyle() == "--"


def _pixels(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(float) / 255


def _at(fig, ax, t_s, y):
    """The RGB (0-1) of the figure's pixel at data point (t_s, y) of ``ax``."""
    image = _pixels(fig)
    x_px, y_px = ax.transData.transform((t_s, y))
    return image[image.shape[0] - 1 - int(round(y_px)), int(round(x_px))]


def test_the_band_is_filled_and_the_blind_spans_shaded_by_pixels():
    cols = _cols(with_truth=False)
    cols["range_m"][30] = 1.0  # room above the band
    fig = range_angle_figure(cols, 0.45)
    ax = fig.axes[0]
    above = 0.9
    band = _at(fig, ax, 2.5, 0.68 + 0.07)     # inside 2 sigma (0.10 m), away from the line and the points
    outside = _at(fig, ax, 2.5, above)        # above the band: the axes' white
    blind = _at(fig, ax, 1.25, above)         # in the first blind span, above the band
    assert np.allclose(outside, 1.0, atol=0.02)
    tint = (band - 1.0) / (np.array(to_rgb(FILTER_COLOR)) - 1.0)  # the share of the filter's colour
    assert np.all(tint > 0.15) and np.all(tint < 0.4)
    assert np.allclose(blind, to_rgb(BLIND_COLOR), atol=0.03)


def test_fig5_layout_is_a_row_per_test_named_on_the_left():
    runs = [(f"test {i}, filter on", _cols(with_truth=i % 2 == 0)) for i in range(5)]
    fig = fig5_figure(runs, 0.45)
    assert len(fig.axes) == 10
    rows = fig.subfigs
    assert [r._supylabel.get_text() for r in rows] == [f"TEST {i}\nFILTER ON" for i in range(5)]
    assert [ax.get_ylabel() for ax in rows[0].axes] == ["range (m)", "angle (deg)"]
    assert "true" not in [line.get_label() for line in rows[1].axes[0].get_lines()]
    width, height = fig.get_size_inches()
    assert height > width  # a portrait page, as the report's
