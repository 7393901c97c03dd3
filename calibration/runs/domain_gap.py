"""The domain gap: the twin's onboard frames against the recorded runs', statistic by statistic.

    python -m calibration.runs.domain_gap [RUN_DIR ...]

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/runs/domain_gap.py".
"""
from __future__ import annotations

import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from calibration.runs.ball_disc import disc_range_m
from calibration.runs.odometry import OdometryConfig, estimate_yaw
from controller.params import preset
from controller.perception import detect
from controller.runlog import load_run

DETECTOR = preset("flown2019")
"""The detector run on every frame, real or twin (the settings the 2019 car flew)."""
AREA_DETECTOR = preset("paper")
"""The mask whose area is tabled against range: the ``paper`` preset's, which the twin's range constant assumes."""
SATURATED_LEVEL = 230
"""8-bit level that every channel of a saturated pixel reaches (the window's, Section V)."""
RANGE_BINS_M = (0.3, 0.55, 0.75, 1.0, 1.5)
SHIPPED_RUNS = Path(__file__).resolve().parents[2] / "data" / "real_runs"


@dataclass(frozen=True)
class FrameStats:
    """The statistics of one set of frames (a run's)."""

    name: str
    frames: int
    image_mean: float
    saturated_pct: float
    ball_rgb: tuple[float, float, float]
    ball_green_slope: float
    """Least-squares slope of the ball's median green against the frame mean (levels per level)."""
    peak_by_range: tuple[float, ...]
    """Median p_p per ``RANGE_BINS_M`` bin (NaN where the bin is empty)."""
    area_px_by_range: tuple[float, ...]
    """Median A_L of ``AREA_DETECTOR``'s mask per bin."""
    paper_range_ratio: float
    """Median of ``AREA_DETECTOR``'s Eq. 14 range over the reference range (the truth, or the car's own)."""
    flown_range_ratio: float
    """The same for ``DETECTOR``'s Eq. 14 range (a 2019 run's own: 1)."""
    disc_range_ratio: float
    """The same for the ball's disc range (``calibration.runs.ball_disc``)."""
    odometry_ncc: float
    odometry_confident_pct: float


def _median_by_bin(range_m: np.ndarray, values: np.ndarray) -> tuple[float, ...]:
    out = []
    for low, high in zip(RANGE_BINS_M[:-1], RANGE_BINS_M[1:]):
        inside = (range_m >= low) & (range_m < high)
        out.append(float(np.median(values[inside])) if inside.any() else float("nan"))
    return tuple(out)


def frame_stats(name: str, frames: np.ndarray, t_s: np.ndarray, range_m: np.ndarray) -> FrameStats:
    """The statistics of (N, H, W, 3) uint8 ``frames`` at times ``t_s``; ``range_m`` per frame (NaN: unknown)."""
    means = frames.mean(axis=(1, 2, 3))
    saturated = (frames.min(axis=3) >= SATURATED_LEVEL).mean(axis=(1, 2))
    balls, ball_means, peaks, areas, ranges, ratios, flown, disc = [], [], [], [], [], [], [], []
    for frame, mean, r in zip(frames, means, range_m):
        found = detect(frame, DETECTOR, with_mask=True)
        if not found.visible:  # the detector's min_area_pct: the 2019 car's smallest target
            continue
        balls.append(np.median(frame[found.mask], axis=0))
        ball_means.append(mean)
        peaks.append(found.peak_score)
        paper = detect(frame, AREA_DETECTOR)
        areas.append(paper.area_px)
        ranges.append(r)
        if np.isfinite(r):
            flown.append(found.range_m / r)
            disc.append(disc_range_m(frame, DETECTOR.perception) / r)
        if paper.visible and np.isfinite(r):
            ratios.append(paper.range_m / r)
    ranges_m = np.asarray(ranges, float)
    track = estimate_yaw(frames, t_s)
    ncc = track.pair_ncc[1:]
    ncc = ncc[np.isfinite(ncc)]
    ball = np.median(balls, axis=0) if balls else np.full(3, np.nan)
    spread = len(set(ball_means)) >= 2
    slope = float(np.polyfit(ball_means, np.asarray(balls)[:, 1], 1)[0]) if spread else float("nan")
    return FrameStats(
        name, len(frames), float(np.median(means)), 100.0 * float(np.median(saturated)),
        (float(ball[0]), float(ball[1]), float(ball[2])), slope,
        _median_by_bin(ranges_m, np.asarray(peaks)), _median_by_bin(ranges_m, np.asarray(areas, float)),
        *(_median(values) for values in (ratios, flown, disc)),
        float(np.median(ncc)) if ncc.size else float("nan"),
        100.0 * float(np.mean(ncc >= OdometryConfig().min_ncc)) if ncc.size else float("nan"))


def run_stats(run_dir: Path, name: Optional[str] = None) -> FrameStats:
    """The statistics of a run folder's ``frames.npz``, binned by its telemetry's true range (a twin's
    run) or else its own Eq. 14 range (a car's)."""
    run = load_run(run_dir)
    if run.camera is None:
        raise ValueError(f"{run_dir}: no frames.npz")
    range_column = next((c for c in ("true_range_m", "range_m") if c in run.log), None)
    if range_column is None:
        raise ValueError(f"{run_dir}: its telemetry has no range_m column")
    range_m = np.asarray(run.log[range_column], float)
    range_m = np.where(np.isfinite(range_m) & (range_m > 0), range_m, np.nan)
    return frame_stats(name or run_dir.name, np.asarray(run.camera), np.asarray(run.log["t_s"], float), range_m)


def twin_stats(scenario: str, seed: int = 0) -> FrameStats:
    """The twin's closed loop in ``scenario`` (``paper``, ``seed``), binned by the true range."""
    from twin.run import RunConfig, run
    from twin.scenario.catalog import get_scenario

    with tempfile.TemporaryDirectory() as out:
        run(RunConfig(get_scenario(scenario), preset("paper"), seed=seed, save_frames=True), Path(out))
        return run_stats(Path(out), f"twin {scenario}")


def _median(values: list[float]) -> float:
    """The median of the finite ``values`` (NaN when there are none)."""
    finite = [v for v in values if np.isfinite(v)]
    return float(np.median(finite)) if finite else float("nan")


def _cell(value: float, digits: int = 1) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def table(columns: Sequence[FrameStats]) -> str:
    """A markdown table: one row per statistic, one column per set of frames."""
    bins = [f"{low:g}-{high:g} m" for low, high in zip(RANGE_BINS_M[:-1], RANGE_BINS_M[1:])]
    rows: list[tuple[str, Callable[[FrameStats], str]]] = [
        ("frames", lambda s: str(s.frames)),
        ("image mean (8-bit, median)", lambda s: _cell(s.image_mean)),
        (f"saturated share (all >= {SATURATED_LEVEL}, %)", lambda s: _cell(s.saturated_pct, 2)),
        ("ball median RGB (mask)", lambda s: " ".join(_cell(c, 0) for c in s.ball_rgb)),
        ("ball green vs frame mean, slope", lambda s: _cell(s.ball_green_slope, 2)),
    ]
    rows += [(f"peak score p_p, {b}", lambda s, i=i: _cell(s.peak_by_range[i], 2)) for i, b in enumerate(bins)]
    rows += [(f"paper mask area A_L (px), {b}", lambda s, i=i: _cell(s.area_px_by_range[i], 0))
             for i, b in enumerate(bins)]
    rows += [("paper Eq. 14 range / reference range, median", lambda s: _cell(s.paper_range_ratio, 3)),
             ("2019 car's Eq. 14 range / reference range, median", lambda s: _cell(s.flown_range_ratio, 3)),
             ("ball's disc range / reference range, median", lambda s: _cell(s.disc_range_ratio, 3)),
             ("odometry: median NCC, consecutive frames", lambda s: _cell(s.odometry_ncc, 2)),
             (f"odometry: pairs at NCC >= {OdometryConfig().min_ncc:g} (%)",
              lambda s: _cell(s.odometry_confident_pct, 0))]
    header = "| statistic | " + " | ".join(s.name for s in columns) + " |"
    lines = [header, "|" + "---|" * (len(columns) + 1)]
    lines += ["| " + label + " | " + " | ".join(cell(s) for s in columns) + " |" for label, cell in rows]
    return "\n".join(lines)


def domain_gap(run_dirs: Sequence[Path] = (), scenarios: Optional[Sequence[str]] = None) -> str:
    """The table for ``run_dirs`` (the shipped runs when empty) and the twin's ``scenarios`` (all of
    ``twin list`` when None: the invented ones and the 2019 runs' re-enactments)."""
    from twin.scenario.catalog import SCENARIOS

    dirs = list(run_dirs) or sorted(p.parent for p in SHIPPED_RUNS.glob("*/frames.npz"))
    columns = [run_stats(d, f"real {d.name}") for d in dirs]
    columns += [twin_stats(s) for s in (SCENARIOS if scenarios is None else scenarios)]
    return table(columns)


def main(argv: Sequence[str] = ()) -> int:
    """Print the domain-gap table; a bad run folder is one line on stderr and exit code 2."""
    try:
        print(domain_gap([Path(a) for a in argv]))
    except ValueError as err:
        print(f"domain_gap: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    from twin.sim.gl import choose_backend

    choose_backend()
    sys.exit(main(sys.argv[1:]))
