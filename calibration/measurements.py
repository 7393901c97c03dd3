"""Measurements of a real car, as data: what the calibration fits the twin and the controller to.

The default set (``measurements_2019.toml``) is the report's Section III and the car's two
recorded runs (``[[run]]``: a run folder, relative to the file, whose yaw rate the fit holds the
twin to, ``calibration.run_fit``). A user's file has the same tables; every entry is validated
and a bad one raises ``ValueError`` naming it (``straight[1].sigma_mps: must be > 0``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from controller.tomlfile import load_toml

DEFAULT_MEASUREMENTS = Path(__file__).with_name("measurements_2019.toml")


@dataclass(frozen=True)
class Straight:
    """Both sides at ``duty`` from rest: steady forward speed."""

    duty: float
    speed_mps: float
    sigma_mps: float


@dataclass(frozen=True)
class Spin:
    """Unequal duties: steady yaw rate, counter-clockwise positive."""

    duty_left: float
    duty_right: float
    yaw_rate_dps: float
    sigma_dps: float


@dataclass(frozen=True)
class SpeedDecay:
    """Eq. 5: forward speed ~ exp(-s_d |d_R - d_L|)."""

    s_d: float
    sigma: float


@dataclass(frozen=True)
class StraightCorrection:
    """Eq. 21: the theta_0 that drives the car straight."""

    theta0_deg: float
    sigma_deg: float


@dataclass(frozen=True)
class Camera:
    """Eq. 13-14 constants of the yellow ball."""

    alpha_x_deg_per_pct: float
    sigma_alpha_x_deg_per_pct: float
    beta0_deg: float
    sigma_beta0_deg: float
    range_const_m: float
    sigma_range_const_m: float


@dataclass(frozen=True)
class Ball:
    """Share of the field of view the balls cover at 1 m (Section III)."""

    yellow_area_pct_at_1m: float
    green_area_pct_at_1m: float
    sigma_area_pct: float


@dataclass(frozen=True)
class Run:
    """A recorded run (``telemetry.csv`` and ``frames.npz``): its yaw rate, read from its frames, against the
    twin driven through its logged duties."""

    path: Path
    """The run folder (a relative path in the file is relative to the file's folder)."""
    sigma_dps: float
    """Uncertainty of one frame's yaw rate from the odometry, at full confidence."""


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


def _entry(cls: type, table: Any, where: str) -> Any:
    if not isinstance(table, dict):
        raise ValueError(f"{where}: expected a table, got {table!r}")
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown entry; {where} has {names}")
    values = {}
    for name in names:
        if name not in table:
            raise ValueError(f"{where}.{name}: missing")
        v = table[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where}.{name}: expected a finite number, got {v!r}")
        if name.startswith("sigma") and v <= 0:
            raise ValueError(f"{where}.{name}: an uncertainty must be > 0, got {v!r}")
        if name.startswith("duty") and not 0 <= v <= 1:
            raise ValueError(f"{where}.{name}: a duty must be in [0, 1], got {v!r}")
        if (name.startswith(("speed", "range_const", "alpha_x")) or "area_pct" in name or name == "s_d") and v < 0:
            raise ValueError(f"{where}.{name}: must be >= 0, got {v!r}")
        if "area_pct" in name and v > 100:
            raise ValueError(f"{where}.{name}: a share of the image must be <= 100 %, got {v!r}")
        if name in ("theta0_deg", "beta0_deg") and not -90 <= v <= 90:
            raise ValueError(f"{where}.{name}: an angle from straight ahead must be in [-90, 90] deg, got {v!r}")
        values[name] = float(v)
    return cls(**values)


def _run(table: Any, where: str, base_dir: Path) -> Run:
    """A ``[[run]]`` entry: ``path`` (text) and ``sigma_dps`` (a positive number)."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: expected a table, got {table!r}")
    unknown = sorted(set(table) - {"path", "sigma_dps"})
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown entry; {where} has ['path', 'sigma_dps']")
    path, sigma = table.get("path"), table.get("sigma_dps")
    if not isinstance(path, str) or not path:
        raise ValueError(f"{where}.path: expected the run folder's path as text, got {path!r}")
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not math.isfinite(sigma) or sigma <= 0:
        raise ValueError(f"{where}.sigma_dps: an uncertainty must be a number > 0, got {sigma!r}")
    return Run(base_dir / path, float(sigma))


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
        built[name] = tuple(_entry(cls, row, f"{name}[{i}]") for i, row in enumerate(rows))
    for name, cls in _TABLES.items():
        if name not in data:
            raise ValueError(f"{name}: missing table [{name}]")
        built[name] = _entry(cls, data[name], name)
    if not any(s.speed_mps > 0 for s in built["straight"]):
        raise ValueError("straight: at least one entry must have a speed above 0")
    return Measurements(**built)


def load_measurements(path: str | Path = DEFAULT_MEASUREMENTS) -> Measurements:
    """Read and validate a measurements file; errors name the file and the entry."""
    return load_toml(path, lambda data: measurements_from_dict(data, Path(path).parent), "measurements")
