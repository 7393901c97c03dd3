"""Range and angle against time, as in the report's Fig. 5, with the twin's ground truth.

Raw measurements are crosses, the filter's estimate a line with 2-sigma error bars from
its covariance, the true range and angle a third line, r_d a dashed line, and the spans
where the ball was not visible are shaded. Figures are built with matplotlib's object API
(no pyplot state), so they work headless.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from twin.scenario.faults import draw_faults
from twin.run_summary import blind_spans

Columns = Mapping[str, np.ndarray]

BLIND_COLOR = "0.85"


def _panel(ax: Axes, cols: Columns, raw: str, kf: str, sigma: str, truth: str,
           target: float, label: str) -> None:
    t = cols["t_s"]
    visible = cols["visible"].astype(bool)
    for i, (start, end) in enumerate(blind_spans(t, visible)):
        ax.axvspan(start, end, color=BLIND_COLOR, lw=0, label="not visible" if i == 0 else "_nolegend_")
    ax.plot(t[visible], cols[raw][visible], "x", ms=4, color="tab:red", label="measured")
    ax.errorbar(t, cols[kf], yerr=2.0 * cols[sigma], color="tab:blue", lw=1.2, elinewidth=0.5,
                capsize=0, label="filter (2 sigma)")
    if truth in cols:
        ax.plot(t, cols[truth], color="tab:green", lw=1.2, label="true")
    ax.axhline(target, ls="--", color="k", lw=0.8, label="desired")
    draw_faults(ax, cols)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)


def draw_range_angle(ax_range: Axes, ax_angle: Axes, cols: Columns, desired_range_m: float) -> None:
    """Range on ``ax_range``, angle on ``ax_angle`` (desired angle 0)."""
    _panel(ax_range, cols, "range_m", "kf_range_m", "kf_sigma_range_m", "true_range_m",
           desired_range_m, "range (m)")
    _panel(ax_angle, cols, "angle_deg", "kf_angle_deg", "kf_sigma_angle_deg", "true_angle_deg",
           0.0, "angle (deg)")


def range_angle_figure(cols: Columns, desired_range_m: float, title: Optional[str] = None) -> Figure:
    """One run: range above, angle below."""
    fig = Figure(figsize=(8, 6), layout="constrained")
    ax_range, ax_angle = fig.subplots(2, 1, sharex=True)
    draw_range_angle(ax_range, ax_angle, cols, desired_range_m)
    ax_range.legend(loc="upper right", fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


def fig5_figure(runs: Sequence[tuple[str, Columns]], desired_range_m: float) -> Figure:
    """The report's Fig. 5 layout: one row per test, range left, angle right."""
    fig = Figure(figsize=(11, 2.6 * len(runs)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(runs), 2, squeeze=False))
    for (title, cols), (ax_range, ax_angle) in zip(runs, axes):
        draw_range_angle(ax_range, ax_angle, cols, desired_range_m)
        ax_range.set_title(f"{title}: range", fontsize=9)
        ax_angle.set_title(f"{title}: angle", fontsize=9)
    axes[0, 0].legend(loc="upper right", fontsize=7)
    return fig


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG; returns the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path
