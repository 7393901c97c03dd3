"""A recorded run as a measurement: its yaw-rate time series against the twin driven through its logged duties.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/fit/run_fit.py".
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from calibration.fit.measurements import Run
from calibration.runs.odometry import estimate_yaw, window_rates
from calibration.runs.replay_duties import drive_logged_duties, duty_bins, logged_run
from controller.params import PerceptionParams
from twin.sim.camera_config import CameraConfig
from twin.sim.chassis_params import ChassisParams


@dataclass(frozen=True)
class RunSeries:
    """One recorded run, ready to be compared with the twin: its logged inputs and its odometry."""

    name: str
    t_s: np.ndarray
    duty_left: np.ndarray
    duty_right: np.ndarray
    real_rate_dps: np.ndarray
    """The run's yaw rate per frame from its frames, counter-clockwise positive (NaN where unknown)."""
    rate_from: np.ndarray
    rate_to: np.ndarray
    """First and last frame of each rate's window (-1 where unknown)."""
    confidence: np.ndarray
    """0 to 1 per frame: the mean NCC of the window's consecutive pairs (0 where no rate)."""
    sigma_dps: float

    @property
    def used(self) -> np.ndarray:
        """The frames that enter the fit: a rate and some confidence."""
        return np.isfinite(self.real_rate_dps) & (self.confidence > 0)


def window_confidence(pair_ncc: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Mean of the consecutive pairs' NCC (clipped to 0-1, NaN as 0) over each frame's window, 0 without one."""
    ncc = np.clip(np.nan_to_num(np.asarray(pair_ncc, dtype=float), nan=0.0), 0.0, 1.0)
    out = np.zeros(len(first))
    for i, (lo, hi) in enumerate(zip(first, last)):
        if lo >= 0 and hi > lo:
            out[i] = float(np.mean(ncc[lo + 1:hi + 1]))
    return out


def load_series(run: Run, perception: Optional[PerceptionParams] = None) -> RunSeries:
    """Read a ``[[run]]`` entry's folder and its odometry; ``ValueError`` naming the folder when it cannot be used."""
    recorded, t_s, duty_left, duty_right = logged_run(
        run.path, "a [[run]] is fitted by the yaw rate read from its own frames")
    track = estimate_yaw(recorded.camera, t_s, perception)
    series = RunSeries(recorded.path.name, t_s, duty_left, duty_right, track.yaw_rate_dps, track.rate_from,
                       track.rate_to, window_confidence(track.pair_ncc, track.rate_from, track.rate_to), run.sigma_dps)
    if not series.used.any():
        raise ValueError(f"{run.path}: the odometry finds no yaw rate in its frames; nothing to fit")
    return series


def twin_rates(series: RunSeries, physics: ChassisParams, latency_s: float = CameraConfig().latency_s) -> np.ndarray:
    """The twin's true yaw rate over each frame's window under the run's logged duties (NaN where the run has none)."""
    drive = drive_logged_duties(series.t_s, series.duty_left, series.duty_right, physics=physics,
                                camera=CameraConfig(latency_s=latency_s), render=False)
    return window_rates(series.t_s, drive.yaw_deg, series.rate_from, series.rate_to)


def series_residuals(series: RunSeries, twin_rate_dps: np.ndarray) -> np.ndarray:
    """confidence x (twin - real) / sigma_dps on the frames the fit uses."""
    used = series.used
    return series.confidence[used] * (twin_rate_dps[used] - series.real_rate_dps[used]) / series.sigma_dps


def series_bins(series: RunSeries, twin_rate_dps: np.ndarray) -> list[dict]:
    """``replay_duties.duty_bins`` of the run against the twin's true rates (no twin frames: both twin columns true)."""
    columns = {"duty_left": series.duty_left, "duty_right": series.duty_right,
               "real_yaw_rate_dps": series.real_rate_dps, "twin_yaw_rate_dps": twin_rate_dps,
               "twin_true_yaw_rate_dps": twin_rate_dps}
    return duty_bins(columns, series.rate_from, series.rate_to)

