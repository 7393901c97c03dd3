"""A sweep's results grouped by its axes: rates with Wilson intervals, means with bootstrap intervals, plots.

``summary.csv`` has one line per (axis, value, outcome): ``n``, the estimate and its 95 %
interval. ``summary.md`` has a table per axis. ``plots/AXIS.png`` draws each outcome against
the axis with its interval bars, in a grid (``plot_axis``). Rates (``RATES``) are shares of the
``ok`` runs with their Wilson score interval; means (``MEANS``) have a percentile bootstrap interval (``BOOTSTRAP``
resamples from a fixed seed, so the same results give the same summary).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pyarrow as pa
from matplotlib.figure import Figure

from twin.viz.plots import save_figure

Z95 = 1.959963984540054
"""Two-sided 95 % quantile of the standard normal."""
BOOTSTRAP = 2000
RATES = {"found_again": "found again", "lost_at_end": "lost at end", "bumped": "bumped"}
MEANS = {"rms_range_error_m": "range error (m, rms)", "blind_s": "blind time (s)"}


@dataclass(frozen=True)
class Estimate:
    n: int
    value: float
    low: float
    high: float

    def text(self, spec: str) -> str:
        if self.n == 0:
            return "-"
        return f"{format(self.value, spec)} [{format(self.low, spec)}, {format(self.high, spec)}]"


def wilson(successes: int, n: int, z: float = Z95) -> Estimate:
    """The share ``successes / n`` with its Wilson score interval."""
    if n == 0:
        return Estimate(0, math.nan, math.nan, math.nan)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return Estimate(n, p, max(0.0, centre - half), min(1.0, centre + half))


def newcombe(a: Estimate, b: Estimate) -> Estimate:
    """The difference of two independent shares ``a - b`` with Newcombe's hybrid score interval (method 10)."""
    if a.n == 0 or b.n == 0:
        return Estimate(0, math.nan, math.nan, math.nan)
    d = a.value - b.value
    low = d - math.sqrt((a.value - a.low) ** 2 + (b.high - b.value) ** 2)
    high = d + math.sqrt((a.high - a.value) ** 2 + (b.value - b.low) ** 2)
    return Estimate(min(a.n, b.n), d, low, high)


def bootstrap_mean(values: Sequence[float], seed: int = 0, resamples: int = BOOTSTRAP) -> Estimate:
    """The mean of the finite ``values`` with its 95 % percentile bootstrap interval."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if len(x) == 0:
        return Estimate(0, math.nan, math.nan, math.nan)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
    low, high = np.quantile(means, [0.025, 0.975])
    return Estimate(len(x), float(x.mean()), float(low), float(high))


def _estimates(rows: list[dict[str, Any]]) -> dict[str, Estimate]:
    ok = [r for r in rows if r["status"] == "ok"]
    out = {name: wilson(sum(bool(r[name]) for r in ok), len(ok)) for name in RATES}
    out.update({name: bootstrap_mean([r[name] for r in ok]) for name in MEANS})
    return out


def _label(value: Any) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else format(value, "g") \
        if isinstance(value, float) else str(value)


def group(table: pa.Table, axis: str) -> list[tuple[Any, int, dict[str, Estimate]]]:
    """(value, runs, estimates) per value of ``axis``, in sorted order; runs counts failed ones too."""
    rows = table.to_pylist()
    values = sorted({r[axis] for r in rows}, key=lambda v: (v is None, str(type(v)), v if v is not None else 0))
    return [(v, len(g), _estimates(g)) for v in values for g in [[r for r in rows if r[axis] == v]]]


GRID_COLUMNS = 3
"""``plots/AXIS.png`` puts its outcomes in rows of this many panels."""


def plot_axis(axis: str, groups: list[tuple[Any, int, dict[str, Estimate]]]) -> Figure:
    """Each outcome against ``axis`` with its 95 % interval, in a grid of ``GRID_COLUMNS``: a numeric axis
    along x; named values down y (level, readable names), shared by a row; the runs per value in the
    spare panel."""
    from matplotlib.ticker import PercentFormatter

    outcomes = {**RATES, **MEANS}
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v, _, _ in groups)
    names = [_label(v) for v, _, _ in groups]
    rows = math.ceil((len(outcomes) + 1) / GRID_COLUMNS)
    height = 3.0 if numeric else 0.9 + 0.3 * len(groups)
    fig = Figure(figsize=(11, height * rows), layout="constrained")
    axes = fig.subplots(rows, GRID_COLUMNS, squeeze=False, sharey=not numeric)
    for ax, (name, label) in zip(axes.flat, outcomes.items()):
        est = [e[name] for _, _, e in groups]
        value = np.array([e.value for e in est])
        err = np.maximum([[e.value - e.low for e in est], [e.high - e.value for e in est]], 0.0)
        rate_axis = ax.yaxis if numeric else ax.xaxis
        if numeric:
            ax.errorbar([v for v, _, _ in groups], value, yerr=err, fmt="o-", capsize=3)
            ax.set_xlabel(axis)
        else:
            ax.errorbar(value, np.arange(len(groups)), xerr=err, fmt="o", capsize=3)
            ax.set_yticks(np.arange(len(groups)), names)
            ax.set_ylim(len(groups) - 0.5, -0.5)  # the first value on top
        if name in RATES:
            (ax.set_ylim if numeric else ax.set_xlim)(-0.05, 1.05)
            rate_axis.set_major_formatter(PercentFormatter(1.0))
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(outcomes):]:
        ax.set_axis_off()
    counts = "\n".join(f"  {name}: {runs}" for name, (_, runs, _) in zip(names, groups))
    axes.flat[len(outcomes)].text(0.0, 1.0, f"by {axis}; runs per value:\n{counts}\n\nbars: 95 % intervals "
                                  "(rates: Wilson,\nmeans: bootstrap)", va="top", fontsize=8,
                                  transform=axes.flat[len(outcomes)].transAxes)
    return fig


def check_group_by(axes: Sequence[str], columns: Sequence[str]) -> None:
    """``ValueError`` naming the first of ``axes`` (``--group-by``) that is not one of ``columns``."""
    unknown = [a for a in axes if a not in columns]
    if unknown:
        raise ValueError(f"--group-by {unknown[0]}: not a column of the results; axes: {list(columns)}")


def write_summary(table: pa.Table, axes: Sequence[str], out_dir: Path) -> list[Path]:
    """summary.md, summary.csv and plots/AXIS.png of ``table`` grouped by each of ``axes``."""
    out_dir = Path(out_dir)
    axes = list(axes) or ["test"]
    check_group_by(axes, table.column_names)
    rows = table.to_pylist()
    failed = sum(r["status"] != "ok" for r in rows)
    lines = ["# Sweep summary", "", f"{len(rows)} runs, {failed} failed. Rates: share of the ok runs, "
             "95 % Wilson interval; means: 95 % bootstrap interval.", ""]
    csv_rows = []
    (out_dir / "plots").mkdir(parents=True, exist_ok=True)
    written = []
    for axis in axes:
        groups = group(table, axis)
        head = [axis, "runs", *RATES.values(), *MEANS.values()]
        lines += [f"## by {axis}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for value, runs, est in groups:
            cells = ([_label(value), str(runs)] + [est[n].text(".2f") for n in RATES]
                     + [est[n].text(".3f") for n in MEANS])
            lines.append("| " + " | ".join(cells) + " |")
            csv_rows += [[axis, _label(value), name, e.n, e.value, e.low, e.high] for name, e in est.items()]
        lines += ["", f"![{axis}](plots/{_file_name(axis)}.png)", ""]
        written.append(save_figure(plot_axis(axis, groups), out_dir / "plots" / f"{_file_name(axis)}.png"))
    (out_dir / "summary.md").write_text("\n".join(lines))
    with open(out_dir / "summary.csv", "w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file, lineterminator="\n")
        writer.writerow(["axis", "value", "outcome", "n", "estimate", "low", "high"])
        writer.writerows(csv_rows)
    return [out_dir / "summary.md", out_dir / "summary.csv", *written]


def _file_name(axis: str) -> str:
    return axis.replace(".", "_")
