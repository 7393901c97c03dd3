"""Measurements of a real car, as data: what the calibration fits the twin and the controller to.

The default set (``measurements_2019.toml``) is the report's Section III and the car's two
recorded runs (``[[run]]``: a run folder, relative to the file, whose yaw rate the fit holds the
twin to, ``calibration.fit.run_fit``). A user's file has the same tables; each entry's unit, bound
and equation are in its field's metadata
(``controller.fields``), and a bad one raises ``ValueError`` naming it
(``straight[1].sigma_mps: must be in (0, 10], got 0.0``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from calibration.overhead.tracks import MAX_VIDEO_S
from controller.fields import REQUIRED, from_table, number, text
from controller.tomlfile import load_toml

DEFAULT_MEASUREMENTS = Path(__file__).with_name("measurements_2019.toml")


def _duty(eq: str) -> Any:
    return number(REQUIRED, "duty", 0, 1, eq)


def _sigma(unit: str, high: float, eq: str) -> Any:
    """An uncertainty: above 0, at most ``high``."""
    return number(REQUIRED, unit, 0, high, eq, low_open=True)


@dataclass(frozen=True)
class Straight:
    """Both sides at ``duty`` from rest: steady forward speed."""

    duty: float = _duty("Eq. 5")
    speed_mps: float = number(REQUIRED, "m/s", 0, 10, "Eq. 5")
    sigma_mps: float = _sigma("m/s", 10, "Eq. 5")


@dataclass(frozen=True)
class Spin:
    """Unequal duties: steady yaw rate, counter-clockwise positive."""

    duty_left: float = _duty("Eq. 6")
    duty_right: float = _duty("Eq. 6")
    yaw_rate_dps: float = number(REQUIRED, "deg/s", -3600, 3600, "Eq. 6")
    sigma_dps: float = _sigma("deg/s", 3600, "Eq. 6")


@dataclass(frozen=True)
class SpeedDecay:
    """Eq. 5: forward speed ~ exp(-s_d |d_R - d_L|)."""

    s_d: float = number(REQUIRED, "1 / duty", 0, 100, "Eq. 5")
    sigma: float = _sigma("1 / duty", 100, "Eq. 5")


@dataclass(frozen=True)
class StraightCorrection:
    """Eq. 21: the theta_0 that drives the car straight."""

    theta0_deg: float = number(REQUIRED, "deg", -90, 90, "Eq. 21")
    sigma_deg: float = _sigma("deg", 90, "Eq. 21")


@dataclass(frozen=True)
class Camera:
    """Eq. 13-14 constants of the yellow ball."""

    alpha_x_deg_per_pct: float = number(REQUIRED, "deg per % of the width", 0, 3.6, "Eq. 13")
    sigma_alpha_x_deg_per_pct: float = _sigma("deg per % of the width", 3.6, "Eq. 13")
    beta0_deg: float = number(REQUIRED, "deg", -90, 90, "Eq. 13")
    sigma_beta0_deg: float = _sigma("deg", 90, "Eq. 13")
    range_const_m: float = number(REQUIRED, "m x sqrt(%)", 0, 100, "Eq. 14")
    sigma_range_const_m: float = _sigma("m x sqrt(%)", 100, "Eq. 14")


@dataclass(frozen=True)
class Ball:
    """Share of the field of view the balls cover at 1 m (Section III)."""

    yellow_area_pct_at_1m: float = number(REQUIRED, "% of the image", 0, 100, "Eq. 12")
    green_area_pct_at_1m: float = number(REQUIRED, "% of the image", 0, 100, "Eq. 12")
    sigma_area_pct: float = _sigma("% of the image", 100, "Eq. 12")


@dataclass(frozen=True)
class Run:
    """A recorded run (``telemetry.csv`` and ``frames.npz``): its yaw rate, read from its frames, against the
    twin driven through its logged duties (``calibration.fit.run_fit``)."""

    path: Path = text(REQUIRED, "run folder", "Eq. 6")
    """The run folder (a relative path in the file is relative to the file's folder)."""
    sigma_dps: float = _sigma("deg/s", 3600, "Eq. 6")
    """Uncertainty of one frame's yaw rate from the odometry, at full confidence."""
    overhead_track: Optional[Path] = text(None, "overhead_track.csv of `twin overhead-track`", "Section V")
    """Optional: the run's overhead-video track; the replayed follower's position is fitted to it
    (``calibration.fit.run_fit.track_residuals``; a relative path is relative to the file's folder)."""
    video_offset_s: Optional[float] = number(None, "s", -MAX_VIDEO_S, MAX_VIDEO_S, "Section V")
    """Video time minus log time (``data/overhead/RUN.toml``'s ``[alignment] log_offset_s``); required with a track."""
    sigma_track_m: Optional[float] = number(None, "m", 0, 10, "Section V", low_open=True)
    """Uncertainty of one video frame's follower position (each of x and y); required with a track."""


@dataclass(frozen=True)
class Measurements:
    straight: tuple[Straight, ...]
    spin: tuple[Spin, ...]
    speed_decay: SpeedDecay
    straight_correction: StraightCorrection
    camera: Camera
    ball: Ball
    run: tuple[Run, ...] = ()


_TABLES = {"speed_decay": SpeedDecay, "straight_correction": StraightCorrection, "camera": Camera, "ball": Ball}
_ARRAYS = {"straight": Straight, "spin": Spin}


def _run(table: Any, where: str, base_dir: Path) -> Run:
    """A ``[[run]]`` entry, its ``path`` (and ``overhead_track``) taken relative to ``base_dir``."""
    if not isinstance(table, dict):
        return from_table(Run, where, table)  # the one-line error for a non-table
    values = {"video_offset_s": None, "sigma_track_m": None, **table}
    track = values.pop("overhead_track", None)
    run = from_table(Run, where, {**values, "overhead_track": "none" if track is None else track})
    video = [name for name in ("video_offset_s", "sigma_track_m") if values[name] is not None]
    if track is None and video:
        raise ValueError(f"{where}.{video[0]}: only with an overhead_track")
    if track is not None and len(video) < 2:
        missing = "sigma_track_m" if video == ["video_offset_s"] else "video_offset_s"
        raise ValueError(f"{where}.{missing}: missing (an overhead_track needs video_offset_s and sigma_track_m)")
    return dataclasses.replace(run, path=base_dir / run.path,
                               overhead_track=None if track is None else base_dir / run.overhead_track)


def measurements_from_dict(data: dict[str, Any], base_dir: Path = Path(".")) -> Measurements:
    """Validated measurements from the TOML tables; ``[[run]]`` paths are taken relative to ``base_dir``."""
    unknown = sorted(set(data) - set(_TABLES) - set(_ARRAYS) - {"run"})
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown table; expected {sorted(_ARRAYS) + sorted(_TABLES) + ['run']}")
    runs = data.get("run", [])
    if not isinstance(runs, list):
        raise ValueError("run: expected [[run]] entries")
    built: dict[str, Any] = {"run": tuple(_run(row, f"run[{i}]", base_dir) for i, row in enumerate(runs))}
    for name, cls in _ARRAYS.items():
        rows = data.get(name)
        if not isinstance(rows, list) or not rows:
            raise ValueError(f"{name}: expected one or more [[{name}]] entries")
        built[name] = tuple(from_table(cls, f"{name}[{i}]", row) for i, row in enumerate(rows))
    for name, cls in _TABLES.items():
        if name not in data:
            raise ValueError(f"{name}: missing table [{name}]")
        built[name] = from_table(cls, name, data[name])
    if not any(s.speed_mps > 0 for s in built["straight"]):
        raise ValueError("straight: at least one entry must have a speed above 0")
    return Measurements(**built)


def load_measurements(path: str | Path = DEFAULT_MEASUREMENTS) -> Measurements:
    """Read and validate a measurements file; errors name the file and the entry."""
    return load_toml(path, lambda data: measurements_from_dict(data, Path(path).parent), "measurements")
