"""A recorded run as a measurement: its yaw-rate time series against the twin driven through its logged duties,
and, when given, its overhead-video track against the replayed follower's position (after the best rigid move).

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/fit/run_fit.py".
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from calibration.fit.measurements import Run
from calibration.overhead import tracks as overhead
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
    consistent: Optional[np.ndarray] = None
    """Per frame: the direct match with the frame before agrees with the solved yaw (``YawTrack.pair_consistent``)."""
    track: Optional[np.ndarray] = None
    """The run's overhead-video track (``calibration.overhead.tracks.TRACK_COLUMNS``), None without one."""
    video_offset_s: float = 0.0
    """Video time minus log time."""
    sigma_track_m: float = 0.05
    """Uncertainty of the video's follower position, each of x and y."""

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
    video = {} if run.overhead_track is None else {
        "track": load_track(run.overhead_track, t_s, run.video_offset_s), "video_offset_s": run.video_offset_s,
        "sigma_track_m": run.sigma_track_m}
    series = RunSeries(recorded.path.name, t_s, duty_left, duty_right, track.yaw_rate_dps, track.rate_from,
                       track.rate_to, window_confidence(track.pair_ncc, track.rate_from, track.rate_to), run.sigma_dps,
                       np.asarray(track.pair_consistent, dtype=bool), **video)
    if not series.used.any():
        raise ValueError(f"{run.path}: the odometry finds no yaw rate in its frames; nothing to fit")
    return series


def load_track(path: Path, t_s: np.ndarray, video_offset_s: float) -> np.ndarray:
    """An ``overhead_track.csv``; ``ValueError`` naming it when it places the follower in fewer than 3 frames
    within the log (log time + ``video_offset_s`` = video time)."""
    try:
        track = overhead.read_table(path, overhead.TRACK_COLUMNS)
    except (KeyError, ValueError):
        raise ValueError(f"{path}: expected the columns {', '.join(overhead.TRACK_COLUMNS)} of `twin overhead-track` "
                         "with numbers or empty cells") from None
    if track.ndim != 2 or len(track) == 0:
        raise ValueError(f"{path}: no rows")
    seen = _placed_within(track, t_s, video_offset_s)
    if seen.sum() < 3:
        raise ValueError(f"{path}: the follower is placed in {int(seen.sum())} video frames within the log at "
                         f"video_offset_s = {video_offset_s:g} s; at least 3 are needed")
    return track


@dataclass(frozen=True)
class TwinRun:
    """The twin driven through one run's logged duties (``replay_duties.drive_logged_duties``, no frames)."""

    rate_dps: np.ndarray
    """True heading change over each of the run's odometry windows (NaN where it has none)."""
    capture_s: np.ndarray
    """When each frame's pose was taken: its logged time, earlier for the second of a pair (``pair_lag_s``)."""
    xy_m: np.ndarray
    """(N, 2) the follower's position at ``capture_s``."""


def twin_run(series: RunSeries, physics: ChassisParams, *, pair_lag_s: float = 0.0,
             latency_s: float = CameraConfig().latency_s) -> TwinRun:
    """The twin's follower under the run's logged duties: its heading sampled when each frame was captured
    (``pair_lag_s``, ``CameraConfig``), so each window's rate is that heading change over the logged times, as
    the real frames' is."""
    drive = drive_logged_duties(series.t_s, series.duty_left, series.duty_right, physics=physics,
                                camera=CameraConfig(latency_s=latency_s, pair_lag_s=pair_lag_s), render=False)
    return TwinRun(window_rates(series.t_s, drive.yaw_deg, series.rate_from, series.rate_to),
                   drive.capture_s, np.column_stack([drive.x_m, drive.y_m]))


def track_fit(series: RunSeries, run: TwinRun) -> Optional[overhead.FollowerFit]:
    """The twin's follower moved rigidly onto the video's (``overhead.follower_fit``); None without a track."""
    if series.track is None:
        return None
    return overhead.follower_fit(series.track, series.video_offset_s, run.capture_s, run.xy_m)


def _placed_within(track: np.ndarray, t_s: np.ndarray, video_offset_s: float) -> np.ndarray:
    log_t = track[:, 0] - video_offset_s
    return np.isfinite(track[:, 4]) & np.isfinite(track[:, 5]) & (log_t >= t_s[0]) & (log_t <= t_s[-1])


def track_frames(series: RunSeries) -> np.ndarray:
    """The video frames that place the follower within the logged times (the track's residuals' frames)."""
    return _placed_within(series.track, series.t_s, series.video_offset_s)


def track_residuals(series: RunSeries, run: TwinRun) -> np.ndarray:
    """(moved twin - video) / sigma_track_m, x and y of each of ``track_frames`` (empty without a track).

    A frame after the twin's last capture (the last frame of a pair, captured early) counts 0, so that the
    residuals keep their number whatever ``pair_lag_s``.
    """
    fit = track_fit(series, run)
    if fit is None:
        return np.empty(0)
    frames = track_frames(series)
    difference = fit.moved_xy[frames] - series.track[frames, 4:6]
    return np.nan_to_num(difference, nan=0.0).ravel() / series.sigma_track_m


def frame_columns(series: RunSeries, twin_rate_dps: np.ndarray) -> dict[str, np.ndarray]:
    """The columns ``replay_duties.frame_fit`` reads, the twin's true rates over the run's own windows."""
    consistent = series.consistent if series.consistent is not None else np.ones(len(series.t_s), bool)
    return {"duty_left": series.duty_left, "duty_right": series.duty_right,
            "real_yaw_rate_dps": series.real_rate_dps, "real_pair_consistent": consistent,
            "twin_true_yaw_rate_dps": twin_rate_dps, "twin_yaw_rate_dps": twin_rate_dps}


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

