"""Duties -> range and angle rates: the car's motion model of Eq. 5-8.

One home for the model, used by the filter's control vector (``controller.tracker``) and by the
fits of the constants to logged runs (``calibration.fit.motion_fit``, ``calibration.fit.section3_runs``).
Every function takes scalars or numpy arrays of duties.
"""
from __future__ import annotations

import numpy as np

from controller.params import MotionParams

ArrayLike = float | np.ndarray


def rates(speed_full_mps: float, speed_decay: float, yaw_rate_full_dps: float,
          duty_left: ArrayLike, duty_right: ArrayLike, dt_s: float = 1.0) -> tuple[ArrayLike, ArrayLike]:
    """Eq. 5-6 with no dead band: (range m, angle deg) changed over ``dt_s`` (by default the rates, per s).

    range rate = -s_R (d_R + d_L) exp(-s_d |d_R - d_L|) / 2 (the car closes on a standing ball);
    angle rate = s_theta (d_R - d_L) (turning left moves the ball right, to larger angles).
    """
    left, right = np.asarray(duty_left, float), np.asarray(duty_right, float)
    range_rate = -0.5 * dt_s * speed_full_mps * (left + right) * np.exp(-speed_decay * np.abs(right - left))
    return range_rate, dt_s * yaw_rate_full_dps * (right - left)


def moving(duty_left: ArrayLike, duty_right: ArrayLike, dead_band_duty: float) -> ArrayLike:
    """Eq. 8: the car moves only when max(d_R, d_L) reaches the dead band."""
    return np.maximum(duty_left, duty_right) >= dead_band_duty


def control_rates(m: MotionParams, duty_left: ArrayLike, duty_right: ArrayLike,
                  dt_s: float = 1.0) -> tuple[ArrayLike, ArrayLike]:
    """Eq. 5, 6 and 8: ``rates`` with the constants of ``m``, zero below the dead band."""
    range_rate, angle_rate = rates(m.speed_full_mps, m.speed_decay, m.yaw_rate_full_dps, duty_left, duty_right, dt_s)
    on = moving(duty_left, duty_right, m.dead_band_duty)
    return np.where(on, range_rate, 0.0), np.where(on, angle_rate, 0.0)


def control_vector(dt_s: float, duty_left: float, duty_right: float, m: MotionParams) -> np.ndarray:
    """Eq. 7: U = (u_r, u_theta, 0, 0), the changes over one step of ``dt_s`` seconds."""
    u_r, u_theta = control_rates(m, duty_left, duty_right, dt_s)
    return np.array([float(u_r), float(u_theta), 0.0, 0.0])
