"""Each part of one fitted twin against its target: Section III's speeds and spins (Eq. 5-6), each recorded run's
per-frame yaw rate (``replay_duties.frame_fit``) and, when given, its overhead-video track (Section V).

The per-frame targets are ``docs/fidelity.md``'s: RMS of twin minus real over a run's consistent frames
at most 6 deg/s, over its pivot frames at most 8 deg/s, and the replayed follower within 5 cm RMS of the video's.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional, Sequence

from calibration.fit.measurements import Measurements
from calibration.fit.physics_fit import Observation
from calibration.fit.run_fit import RunSeries, frame_columns, track_fit
from calibration.fit.target_table import Row, finite_or_none, section3_rows
from calibration.runs.replay_duties import frame_fit

FRAME_RMS_TARGET_DPS = 6.0
"""Per-frame yaw-rate RMS, twin minus real, over a run's consistent frames."""
PIVOT_RMS_TARGET_DPS = 8.0
"""The same over its pivot frames (``replay_duties.PIVOT_INNER_MAX``, ``PIVOT_OUTER_MIN``)."""
TRACK_RMS_TARGET_M = 0.05
"""The replayed follower against the video's, RMS after the best rigid move."""


def _within(value: float, target: float) -> bool:
    return math.isfinite(value) and value <= target


@dataclass(frozen=True)
class RunPart:
    """One recorded run against the twin: its per-frame yaw rate and its video track."""

    name: str
    frames: int
    """Consistent frames with a rate (``FrameFit.frames``)."""
    pivot_frames: int
    yaw_rms_dps: float
    """RMS of the twin's true rate minus the run's over them (``FrameFit.true_rms_dps``, the run's windows)."""
    pivot_yaw_rms_dps: float
    track_frames: int = 0
    """Video frames where both the video and the replay place the follower (0 without a track)."""
    track_rms_m: float = math.nan
    """RMS distance to the video's follower after the best rigid move (NaN without a track)."""

    @property
    def yaw_within(self) -> bool:
        return _within(self.yaw_rms_dps, FRAME_RMS_TARGET_DPS)

    @property
    def pivot_within(self) -> Optional[bool]:
        """None when the run has no pivot frame (not judged)."""
        return None if self.pivot_frames == 0 else _within(self.pivot_yaw_rms_dps, PIVOT_RMS_TARGET_DPS)

    @property
    def track_within(self) -> Optional[bool]:
        """None without a track."""
        return None if self.track_frames == 0 else _within(self.track_rms_m, TRACK_RMS_TARGET_M)

    def to_dict(self) -> dict:
        out = {key: finite_or_none(v) if isinstance(v, float) else v for key, v in asdict(self).items()}
        track_cm = finite_or_none(100.0 * self.track_rms_m)
        out.pop("track_rms_m")
        return {**out, "track_rms_cm": track_cm, "yaw_target_dps": FRAME_RMS_TARGET_DPS,
                "pivot_target_dps": PIVOT_RMS_TARGET_DPS, "track_target_cm": 100.0 * TRACK_RMS_TARGET_M,
                "yaw_within": self.yaw_within, "pivot_within": self.pivot_within, "track_within": self.track_within}


@dataclass(frozen=True)
class JointParts:
    """The residual of each part of the joint fit."""

    section3: tuple[Row, ...]
    runs: tuple[RunPart, ...]
    pair_lag_s: float

    @property
    def met(self) -> int:
        """How many targets are met (each Section III row; each run's yaw, and its pivot and track when judged)."""
        return sum(r.within for r in self.section3) + sum(
            p.yaw_within + bool(p.pivot_within) + bool(p.track_within) for p in self.runs)

    @property
    def targets(self) -> int:
        return len(self.section3) + sum(1 + (p.pivot_within is not None) + (p.track_within is not None)
                                        for p in self.runs)

    def to_dict(self) -> dict:
        return {"pair_lag_s": self.pair_lag_s, "met": self.met, "targets": self.targets,
                "section3": [row.to_dict() for row in self.section3], "runs": [p.to_dict() for p in self.runs]}


def run_part(series: RunSeries, observation: Observation, index: int) -> RunPart:
    """Run ``index`` of ``observation`` against its series."""
    fit = frame_fit(frame_columns(series, observation.runs[index]))
    track = track_fit(series, observation.twin_runs[index]) if observation.twin_runs else None
    video = {} if track is None else {"track_frames": track.frames, "track_rms_m": track.rms_m}
    return RunPart(series.name, fit.frames, fit.pivot_frames, fit.true_rms_dps, fit.true_pivot_rms_dps, **video)


def joint_parts(measurements: Measurements, observation: Observation, series: Sequence[RunSeries]) -> JointParts:
    """Section III's rows, and each run's per-frame and video residual, of the twin in ``observation``."""
    return JointParts(tuple(section3_rows(measurements, observation)),
                      tuple(run_part(run, observation, i) for i, run in enumerate(series)), observation.pair_lag_s)


def mark(ok: Optional[bool]) -> str:
    """A target's verdict: ``yes``, ``NO``, or ``-`` where it is not judged."""
    return "-" if ok is None else "yes" if ok else "NO"


def format_parts(parts: JointParts) -> str:
    """The parts as text: Section III's rows, then one line per run."""
    lines = [f"each part against its target (pair lag {parts.pair_lag_s:.3f} s): {parts.met} of {parts.targets} met"]
    for r in parts.section3:
        lines.append(f"  Section III {r.measurement}: {r.twin:.4g} {r.unit} against {r.target:g}, {r.error_text} "
                     f"(allowed {r.allowed_text}): {mark(r.within)}")
    for p in parts.runs:
        track = ("no video track" if p.track_within is None else
                 f"video {100 * p.track_rms_m:.1f} cm RMS over {p.track_frames} frames "
                 f"(<= {100 * TRACK_RMS_TARGET_M:g}): {mark(p.track_within)}")
        pivot = ("no pivot frame" if p.pivot_frames == 0 else f"pivot {p.pivot_yaw_rms_dps:.1f} over {p.pivot_frames} "
                 f"(<= {PIVOT_RMS_TARGET_DPS:g}): {mark(p.pivot_within)}")
        lines.append(f"  run {p.name}: per-frame yaw RMS {p.yaw_rms_dps:.1f} deg/s over {p.frames} consistent frames "
                     f"(<= {FRAME_RMS_TARGET_DPS:g}): {mark(p.yaw_within)}; {pivot}; {track}")
    return "\n".join(lines)
