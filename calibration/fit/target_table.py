"""The calibration's table: each measurement, its target, the twin after the fit, the error.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/fit/target_table.py".
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional, Sequence

from calibration.fit.ball_renders import TwinCamera
from calibration.fit.consistency import speed_decay_conflict, yellow_area_conflict
from calibration.fit.controller_fit import TwinMotion
from calibration.fit.measurements import Measurements
from calibration.fit.physics_fit import Observation
from twin.sim.fixed_duty_motion import STILL_MPS

SPEED_REL = 0.02
SPIN_REL = 0.03
SPEED_DECAY_REL = 0.30
THETA0_DEG = 5.0
ALPHA_X_DEG_PER_PCT = 0.01
BETA0_DEG = 0.5
RANGE_CONST_REL = 0.10


@dataclass(frozen=True)
class Row:
    """One line of the table; ``error`` is in % of the target when ``relative``, else in ``unit``."""

    measurement: str
    unit: str
    target: float
    twin: float
    tolerance: float
    relative: bool
    conflict: str = ""
    """Why no car meeting the other measurements can meet this one (empty when one can)."""

    @property
    def error(self) -> float:
        difference = self.twin - self.target
        return 100.0 * difference / abs(self.target) if self.relative else difference

    @property
    def within(self) -> bool:
        return math.isfinite(self.error) and abs(self.error) <= (100.0 * self.tolerance
                                                                 if self.relative else self.tolerance)

    @property
    def error_text(self) -> str:
        """``error`` with its unit: % of the target when ``relative``."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.error:+.1f} %" if self.relative else f"{round(self.error, 6):+.3g}{unit}"

    @property
    def allowed_text(self) -> str:
        """``tolerance`` with its unit."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{100 * self.tolerance:.0f} %" if self.relative else f"{self.tolerance:g}{unit}"

    def to_dict(self) -> dict:
        return {**asdict(self), "error": finite_or_none(self.error), "within": self.within,
                "twin": finite_or_none(self.twin)}


def finite_or_none(value: float) -> Optional[float]:
    return value if math.isfinite(value) else None


def _straight_row(duty: float, target: float, twin: float) -> Row:
    if target == 0.0:
        return Row(f"speed at duty {duty:g}, from rest", "m/s", 0.0, twin, STILL_MPS, False)
    return Row(f"speed at duty {duty:g}", "m/s", target, twin, SPEED_REL, True)


def section3_rows(m: Measurements, observation: Observation) -> list[Row]:
    """The straight runs and the spins of ``m`` (Eq. 5-6) against the twin."""
    rows = [_straight_row(s.duty, s.speed_mps, o.speed_mps) for s, o in zip(m.straight, observation.straight)]
    return rows + [Row(f"spin, left {s.duty_left:g} / right {s.duty_right:g} (CCW +)", "deg/s", s.yaw_rate_dps,
                       o.yaw_rate_dps, SPIN_REL, True) for s, o in zip(m.spin, observation.spin)]


def table_rows(m: Measurements, observation: Observation, motion: TwinMotion, camera: TwinCamera) -> list[Row]:
    """Every measurement of ``m`` against the fitted twin."""
    rows = section3_rows(m, observation)
    c, ball = m.camera, m.ball
    rows += [
        Row("s_d, Eq. 5 (fitted to the twin's unequal-duty runs)", "", m.speed_decay.s_d, motion.speed_decay,
            SPEED_DECAY_REL, True, speed_decay_conflict(m)),
        Row("theta_0 that drives straight, Eq. 21", "deg", m.straight_correction.theta0_deg, motion.theta0_deg,
            THETA0_DEG, False),
        Row("alpha_x, Eq. 13", "deg/%", c.alpha_x_deg_per_pct, camera.fit.alpha_x_deg_per_pct,
            ALPHA_X_DEG_PER_PCT, False),
        Row("beta_0, Eq. 13", "deg", c.beta0_deg, camera.fit.beta0_deg, BETA0_DEG, False),
        Row("range constant, Eq. 14 (yellow)", "m/sqrt(%)", c.range_const_m, camera.fit.range_const_m,
            RANGE_CONST_REL, True),
        Row("yellow ball at 1 m", "% of image", ball.yellow_area_pct_at_1m, camera.yellow_area_pct_at_1m,
            ball.sigma_area_pct, False, yellow_area_conflict(m)),
        Row("green ball at 1 m", "% of image", ball.green_area_pct_at_1m, camera.green_area_pct_at_1m,
            ball.sigma_area_pct, False),
    ]
    return rows


def _number(value: float) -> str:
    return f"{round(value, 6):.4g}" if math.isfinite(value) else "n/a"


def format_table(rows: Sequence[Row]) -> str:
    """A Markdown table: measurement, target, twin after the fit, error, allowed, within, note."""
    lines = ["| measurement | target | twin after fit | error | allowed | ok | note |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        unit = f" {r.unit}" if r.unit else ""
        lines.append(f"| {r.measurement} | {_number(r.target)}{unit} | {_number(r.twin)}{unit} | {r.error_text} | "
                     f"{r.allowed_text} | "
                     f"{'yes' if r.within else 'NO'} | {r.conflict} |")
    return "\n".join(lines)
