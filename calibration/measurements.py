"""Measurements of a real car, as data: what the calibration fits the twin and the controller to.

The default set (``measurements_2019.toml``) is the report's Section III. A user's file has
the same tables; every entry is validated and a bad one raises ``ValueError`` naming it
(``straight[1].sigma_mps: must be > 0``).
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
class Measurements:
    straight: tuple[Straight, ...]
    spin: tuple[Spin, ...]
    speed_decay: SpeedDecay
    straight_correction: StraightCorrection
    camera: Camera
    ball: Ball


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


def measurements_from_dict(data: dict[str, Any]) -> Measurements:
    """Validated measurements from the TOML tables."""
    unknown = sorted(set(data) - set(_TABLES) - set(_ARRAYS))
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown table; expected {sorted(_ARRAYS) + sorted(_TABLES)}")
    built: dict[str, Any] = {}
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
    return load_toml(path, measurements_from_dict, "measurements")
