"""State -> duties: the steering law of Eq. 21 (Control Step 7)."""
from __future__ import annotations

import math
from typing import NamedTuple

from controller.params import SteeringParams

STOP_NOT_FINITE = "not_finite"
"""Why a step commanded a stop: the law's input or arithmetic was not finite (NaN, inf)."""
STOP_COAST_LIMIT = "coast_limit"
"""... the filter coasted blind longer than ``tracker.max_coast_s``."""
STOP_NO_BALL = "no_ball"
"""... the filter is off and the ball is not visible."""


class Duties(NamedTuple):
    """PWM duties of the left and right wheel pairs, in [0, 1], and the intermediates of Eq. 21."""

    duty_left: float
    duty_right: float
    throttle_duty: float
    """Eq. 21, d_t."""
    command_angle_deg: float
    """Eq. 21, phi_s."""
    stop_reason: str = ""
    """Why the step commanded a stop (``STOP_*``), or "" when the law steered."""


STOP = Duties(0.0, 0.0, 0.0, 0.0)


def stop(reason: str) -> Duties:
    """Both duties 0, with the reason."""
    return STOP._replace(stop_reason=reason)


def clip(value: float, low: float, high: float) -> float:
    """``value`` within [low, high]; NaN stays NaN (``max``/``min`` alone would turn it into a bound)."""
    return value if math.isnan(value) else max(low, min(high, value))


def steer(range_m: float, angle_deg: float, p: SteeringParams) -> Duties:
    """Eq. 21: duties from the range and angle to the ball.

    phi_s = clip(alpha_s theta + theta_0, +-90); d_t = clip(alpha_r (r - r_d) + alpha_theta |theta|, 0, 1);
    the wheels on the inside of the turn get s_s d_t cos(phi_s), the outer ones d_t.
    The flown variant clips alpha_s theta before adding theta_0 and stops the inner wheels
    beyond ``inner_cutoff_deg``. A non-finite input, or arithmetic that gives NaN, commands
    a stop (``STOP_NOT_FINITE``): never a full throttle.
    """
    if not (math.isfinite(range_m) and math.isfinite(angle_deg)):
        return stop(STOP_NOT_FINITE)
    steer_deg = p.steer_gain * angle_deg
    if p.clip_steer_before_offset:
        steer_deg = clip(steer_deg, -90.0, 90.0)
    phi = clip(steer_deg + p.theta0_deg, -90.0, 90.0)
    throttle = clip(
        p.throttle_gain_per_m * (range_m - p.desired_range_m)
        + p.angle_throttle_gain_per_deg * abs(angle_deg),
        0.0,
        1.0,
    )
    inner = p.inner_scale * throttle * math.cos(math.radians(phi))
    if p.inner_cutoff_deg is not None and abs(phi) > p.inner_cutoff_deg:
        inner = 0.0
    if not (math.isfinite(phi) and math.isfinite(inner)):  # a NaN throttle makes inner NaN too
        return stop(STOP_NOT_FINITE)
    if phi <= 0:
        return Duties(inner, throttle, throttle, phi)
    return Duties(throttle, inner, throttle, phi)
