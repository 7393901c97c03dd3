"""twin/viz/plots.py: the figure's axes, labels and series, checked through matplotlib's objects."""
import numpy as np
from matplotlib.container import ErrorbarContainer

from twin.viz.plots import fig5_figure, range_angle_figure
from twin.run_summary import blind_spans


def _cols(n=50, with_truth=True):
    t = np.arange(n) * 0.1
    visible = np.ones(n, bool)
    visible[10:15] = False
    visible[40:] = False
    cols = {
        "t_s": t, "visible": visible, "range_m": np.where(visible, 0.7, 0.0),
        "angle_deg": np.where(visible, -3.0, 0.0), "kf_range_m": np.full(n, 0.68),
        "kf_angle_deg": np.full(n, -2.5), "kf_sigma_range_m": np.full(n, 0.05),
        "kf_sigma_angle_deg": np.full(n, 1.0),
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
        labels = [line.get_label() for line in ax.get_lines()]
        assert {"measured", "true", "desired"} <= set(labels)
        measured = next(l for l in ax.get_lines() if l.get_label() == "measured")
        assert measured.get_marker() == "x" and len(measured.get_xdata()) == 35  # visible frames only
        assert next(l for l in ax.get_lines() if l.get_label() == "true").get_ydata()[0] == truth
        desired = next(l for l in ax.get_lines() if l.get_label() == "desired")
        assert desired.get_linestyle() == "--" and desired.get_ydata()[0] == target
        bars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        assert len(bars) == 1 and bars[0].get_label() == "filter (2 sigma)"
        spans = [p for p in ax.patches if p.get_label() in ("not visible", "_nolegend_")]
        assert len(spans) == 2  # the two blind spans
    assert fig.get_suptitle() == "circle"


def test_errorbars_are_two_sigma():
    fig = range_angle_figure(_cols(), 0.45)
    bars = next(c for c in fig.axes[0].containers if isinstance(c, ErrorbarContainer))
    segments = bars.lines[2][0].get_segments()
    lengths = {round(float(s[1, 1] - s[0, 1]), 9) for s in segments}
    assert lengths == {0.2}  # 2 x 2 sigma, sigma = 0.05 m


def test_fig5_layout_is_a_row_per_test():
    runs = [(f"test {i}", _cols(with_truth=i % 2 == 0)) for i in range(5)]
    fig = fig5_figure(runs, 0.45)
    assert len(fig.axes) == 10
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:2] == ["test 0: range", "test 0: angle"] and titles[-1] == "test 4: angle"
    assert "true" not in [l.get_label() for l in fig.axes[2].get_lines()]
