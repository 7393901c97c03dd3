"""The motion model of Eq. 5-6 (s_R, s_d, s_theta) from logged runs.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/fit/motion_fit.py".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from controller.motion import control_rates, moving, rates
from controller.params import MotionParams
from controller.telemetry import read_telemetry

MIN_FRAMES = 3
"""Frames above the dead band the fit needs: one per constant."""
LOG_COLUMNS = ("visible", "duty_left", "duty_right", "kf_range_rate", "kf_angle_rate")
"""The telemetry columns ``motion_rows`` uses; all but ``visible`` must hold finite numbers."""


@dataclass(frozen=True)
class MotionFit:
    speed_full_mps: float
    speed_decay: float
    yaw_rate_full_dps: float
    sigma: tuple[float, float, float]
    """One-sigma errors of the three, from the Jacobian at the solution."""
    rows: int


def read_motion_log(path: str | Path) -> dict[str, np.ndarray]:
    """The columns ``motion_rows`` uses, from a telemetry CSV; bad input raises ``ValueError`` naming the file."""
    cols = read_telemetry(path)
    missing = [name for name in LOG_COLUMNS if name not in cols]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; motion-fit needs telemetry written "
                         "by this project's follower (`twin run` or `follower-car run`)")
    for name in LOG_COLUMNS[1:]:
        bad = next((i for i, cell in enumerate(cols[name]) if not _finite_number(cell)), None)
        if bad is not None:
            raise ValueError(f"{path} line {bad + 2}: {name} is {str(cols[name][bad])!r}, expected a finite number")
    return {name: cols[name] for name in LOG_COLUMNS}


def _finite_number(cell: object) -> bool:
    try:
        return math.isfinite(float(cell))
    except ValueError:
        return False


def motion_rows(cols: Mapping[str, np.ndarray], dead_band_duty: float = 0.6,
                applied: Optional[MotionParams] = None) -> np.ndarray:
    """(d_L, d_R, range rate, angle rate): the duties of frame i-1 with the rates after frame i.

    ``applied``: the motion model whose control vector the run's filter added (None when it
    added none); its rates for the same duties are added to the logged ones.
    """
    left, right = cols["duty_left"][:-1], cols["duty_right"][:-1]
    ok = moving(left, right, dead_band_duty) & cols["visible"][1:].astype(bool)
    range_rate, angle_rate = cols["kf_range_rate"][1:], cols["kf_angle_rate"][1:]
    if applied is not None:
        u_r, u_theta = control_rates(applied, left, right)
        range_rate, angle_rate = range_rate + u_r, angle_rate + u_theta
    return np.column_stack([left, right, range_rate, angle_rate])[ok]


def fit_motion(rows: np.ndarray, range_rate_sigma: float = 0.05, angle_rate_sigma: float = 5.0,
               start: Sequence[float] = (0.5, 5.0, 130.0)) -> MotionFit:
    """Least-squares (s_R, s_d, s_theta) from ``motion_rows``, residuals scaled by their sigmas."""
    if len(rows) < MIN_FRAMES:
        raise ValueError(f"need at least {MIN_FRAMES} frames above the dead band to fit s_R, s_d, s_theta; "
                         f"got {len(rows)}")
    left, right, range_rate, angle_rate = rows.T

    def residuals(x: np.ndarray) -> np.ndarray:
        rr, ar = rates(*x, left, right)
        return np.concatenate([(rr - range_rate) / range_rate_sigma, (ar - angle_rate) / angle_rate_sigma])

    sol = least_squares(residuals, np.asarray(start, float), bounds=([0, 0, 0], [5, 50, 1000]))
    jtj = sol.jac.T @ sol.jac
    dof = max(1, 2 * len(rows) - 3)
    scale = 2 * sol.cost / dof
    try:
        sigma = np.sqrt(np.diag(np.linalg.inv(jtj)) * scale)
    except np.linalg.LinAlgError:
        sigma = np.full(3, np.inf)
    return MotionFit(*(float(v) for v in sol.x), tuple(float(s) for s in sigma), len(rows))


def fit_motion_logs(paths: Sequence[str], dead_band_duty: float = 0.6,
                    applied: Optional[MotionParams] = None) -> MotionFit:
    """``fit_motion`` over the rows of several telemetry CSVs (``applied`` as in ``motion_rows``)."""
    logs = [motion_rows(read_motion_log(p), dead_band_duty, applied) for p in paths]
    rows = np.concatenate(logs) if logs else np.zeros((0, 4))
    if len(rows) < MIN_FRAMES:
        raise ValueError(f"{', '.join(map(str, paths))}: {len(rows)} frame(s) with the ball visible and a duty at "
                         f"or above the dead band ({dead_band_duty:g}); the fit needs at least {MIN_FRAMES}")
    return fit_motion(rows)
