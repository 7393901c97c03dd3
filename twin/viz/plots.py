"""Range and angle against time, as in the report's Fig. 5, with the twin's ground truth.

The filter's estimate is a line in a shaded band of 2 sigma from its covariance; the measured
points are filled where the filter steered the car (it took every one), hollow where the raw
measurement steered it (filter off); the true range and angle are a third line, r_d a dotted one.
The spans without the ball are shaded, a raised sheet is a strip along the top, faults are marked
(``twin.scenario.faults.draw_faults``). Figures are built with matplotlib's object API (no pyplot
state), so they work headless.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from twin.run_summary import blind_spans
from twin.scenario.faults import draw_faults
from twin.viz.panels import LOST, SEEN
from twin.viz.panels import SHEET_COLOR as VIDEO_SHEET_COLOR

Columns = Mapping[str, np.ndarray]

BLIND_COLOR = "#f6cfcb"
FILTER_COLOR = "tab:blue"
MEASURED_COLOR = "tab:red"
TRUE_COLOR = "tab:green"
BAND_ALPHA = 0.25
SEEN_COLOR, LOST_COLOR, SHEET_COLOR = (tuple(c / 255 for c in rgb) for rgb in (SEEN, LOST, VIDEO_SHEET_COLOR))
"""The video's colours (``twin.viz.panels``, ``twin.viz.overhead``) as matplotlib takes them."""


def shade_spans(ax: Axes, spans: Sequence[tuple[float, float]], label: str, color: str = BLIND_COLOR, *,
                ymin: float = 0.0, ymax: float = 1.0) -> None:
    """Shade each (start, end) across ``ax`` (a band from ``ymin`` to ``ymax`` of its height), one legend entry."""
    for i, (start, end) in enumerate(spans):
        ax.axvspan(start, end, ymin=ymin, ymax=ymax, color=color, lw=0, zorder=0,
                   label=label if i == 0 else "_nolegend_")


def sheet_spans(cols: Columns) -> list[tuple[float, float]]:
    """(start, end) of each span the sheet was raised (none without a ``sheet_raised`` column)."""
    if "sheet_raised" not in cols:
        return []
    return blind_spans(cols["t_s"], ~np.asarray(cols["sheet_raised"], bool))


def draw_estimate(ax: Axes, t_s: np.ndarray, mean: np.ndarray, sigma: np.ndarray, *, steering: bool,
                  label: str = "filter") -> None:
    """The filter's estimate, a solid line when it steered (dashed when it only watched), in its 2-sigma band."""
    ax.fill_between(t_s, mean - 2.0 * sigma, mean + 2.0 * sigma, color=FILTER_COLOR, alpha=BAND_ALPHA, lw=0,
                    label=f"{label} 2 sigma")
    ax.plot(t_s, mean, color=FILTER_COLOR, lw=1.5, ls="-" if steering else "--",
            label=label if steering else f"{label} (off: not steering)")


def _panel(ax: Axes, cols: Columns, raw: str, kf: str, sigma: str, truth: str,
           target: float, label: str) -> None:
    t = cols["t_s"]
    visible = cols["visible"].astype(bool)
    kalman = bool(np.asarray(cols["kalman_on"], bool).any())
    shade_spans(ax, blind_spans(t, visible), "ball not seen")
    shade_spans(ax, sheet_spans(cols), "sheet raised", SHEET_COLOR, ymin=0.96)
    draw_estimate(ax, t, cols[kf], cols[sigma], steering=kalman)
    if truth in cols:
        ax.plot(t, cols[truth], color=TRUE_COLOR, lw=1.3, label="true")
    if kalman:
        ax.plot(t[visible], cols[raw][visible], "o", ms=3.5, color=MEASURED_COLOR,
                label="measured (the filter took it)")
    else:
        ax.plot(t[visible], cols[raw][visible], "o", ms=4, mfc="none", mew=1.0, color=MEASURED_COLOR,
                label="measured (steered on it raw)")
    ax.axhline(target, ls=":", color="k", lw=1.0, label="desired")
    draw_faults(ax, cols)
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.margins(x=0)


def draw_range_angle(ax_range: Axes, ax_angle: Axes, cols: Columns, desired_range_m: float) -> None:
    """Range on ``ax_range``, angle on ``ax_angle`` (desired angle 0)."""
    _panel(ax_range, cols, "range_m", "kf_range_m", "kf_sigma_range_m", "true_range_m",
           desired_range_m, "range (m)")
    _panel(ax_angle, cols, "angle_deg", "kf_angle_deg", "kf_sigma_angle_deg", "true_angle_deg",
           0.0, "angle (deg)")


def legend_below(fig: Figure, axes: Sequence[Axes], columns: int = 4) -> None:
    """The legend entries of all ``axes``, each label once, under the whole figure."""
    entries: dict[str, object] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncol=columns, fontsize=8,
               frameon=False)


def range_angle_figure(cols: Columns, desired_range_m: float, title: Optional[str] = None) -> Figure:
    """One run: range above, angle below, one legend under both."""
    fig = Figure(figsize=(9, 6.5), layout="constrained")
    ax_range, ax_angle = fig.subplots(2, 1, sharex=True)
    draw_range_angle(ax_range, ax_angle, cols, desired_range_m)
    ax_angle.set_xlabel("time (s)")
    legend_below(fig, [ax_range])
    if title:
        fig.suptitle(title)
    return fig


FIG5_PAGE_IN = (8.27, 11.69)
"""The report's page (A4 portrait), which its Fig. 5 fills."""


def fig5_figure(runs: Sequence[tuple[str, Columns]], desired_range_m: float) -> Figure:
    """The report's Fig. 5 layout on its page: one row per test, named on the left, range-time left,
    angle-time right."""
    fig = Figure(figsize=(FIG5_PAGE_IN[0], max(3.0, FIG5_PAGE_IN[1] * len(runs) / 5)), layout="constrained")
    rows = fig.subfigures(len(runs), 1, squeeze=False)[:, 0]
    for (title, cols), row in zip(runs, rows):
        row.supylabel(title.upper().replace(", ", "\n"), fontsize=8, fontweight="bold")
        ax_range, ax_angle = row.subplots(1, 2)
        draw_range_angle(ax_range, ax_angle, cols, desired_range_m)
        for ax in (ax_range, ax_angle):
            ax.set_xlabel("time (s)", fontsize=7)
            ax.tick_params(labelsize=7)
            ax.yaxis.label.set_size(7)
    legend_below(fig, [ax for row in rows for ax in row.axes])
    return fig


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG; returns the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path
