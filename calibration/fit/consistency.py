"""What a set of measurements allows by itself: bounds that follow from them and Newton's laws.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/fit/consistency.py".
"""
from __future__ import annotations

import math
from typing import Optional

from calibration.fit.measurements import Measurements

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
