"""What a set of measurements allows by itself: bounds that follow from them and Newton's laws.

Two of the report's numbers cannot be met by any car that also meets the others; the
calibration's table names them instead of fitting towards them (``models/follower/README.md``).

- Eq. 5's s_d. In a steady turn the floor's forces on the car sum to zero, so the inner side
  pushes back as hard as the outer side pushes on: its tyres are dragged forward over the floor,
  and its wheels turn faster than they would alone. The car's centre therefore moves at least as
  fast as the inner side drives alone, v(1, d) >= v(d, d) (to within the battery's sag, about
  1 %), and Eq. 5, v(1, d) = s_R (1 + d) / 2 exp(-s_d (1 - d)), gives
  s_d <= ln(s_R (1 + d) / (2 v(d, d))) / (1 - d). The report's 0.52 m/s at duty 1 and 0.31 m/s
  at 0.6 put it at 0.735, not 5.
- The yellow ball's share of the image at 1 m. Eq. 14, r = c / sqrt(A), puts it at c^2 at 1 m:
  0.348 % with the report's c = 0.59, not its 0.59 % (which would need c = 0.768).
"""
from __future__ import annotations

import math
from typing import Optional

from calibration.measurements import Measurements

CONFLICT_SIGMAS = 3.0
"""Two numbers contradict each other when they are more than this many combined sigmas apart."""


def speed_decay_ceiling(measurements: Measurements) -> Optional[float]:
    """The largest Eq. 5 s_d the straight runs allow (above), or ``None`` without a run at duty 1 and one in (0, 1)."""
    full = [s.speed_mps for s in measurements.straight if s.duty == 1.0]
    partial = [(s.duty, s.speed_mps) for s in measurements.straight if 0.0 < s.duty < 1.0 and s.speed_mps > 0.0]
    if not full or not partial or full[0] <= 0.0:
        return None
    s_r = full[0]
    return min(math.log(s_r * (1.0 + d) / (2.0 * v)) / (1.0 - d) for d, v in partial)


def yellow_area_at_1m_pct(measurements: Measurements) -> float:
    """Eq. 14's share of the image of the yellow ball at 1 m: c^2 (in %)."""
    return measurements.camera.range_const_m ** 2


def speed_decay_conflict(measurements: Measurements) -> str:
    """Why the measured s_d is out of reach, or ``""`` when it is within the ceiling."""
    ceiling = speed_decay_ceiling(measurements)
    s_d = measurements.speed_decay.s_d
    if ceiling is None or s_d <= ceiling:
        return ""
    return (f"the straight runs cap s_d at {ceiling:.3g}: a turning car moves at least as fast as its "
            "inner side drives alone (the floor's forces sum to zero)")


def yellow_area_conflict(measurements: Measurements) -> str:
    """Why the measured yellow area at 1 m contradicts Eq. 14's range constant, or ``""``."""
    c, ball = measurements.camera, measurements.ball
    implied = yellow_area_at_1m_pct(measurements)
    sigma = math.hypot(ball.sigma_area_pct, 2.0 * c.range_const_m * c.sigma_range_const_m)
    if abs(ball.yellow_area_pct_at_1m - implied) <= CONFLICT_SIGMAS * sigma:
        return ""
    return (f"Eq. 14 with range constant {c.range_const_m:g} puts it at {implied:.3g} % "
            f"({ball.yellow_area_pct_at_1m:g} % needs {math.sqrt(ball.yellow_area_pct_at_1m):.3g})")
