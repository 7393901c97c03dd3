"""The controller's motion constants measured on the twin, as Sections III-IV define them.

- s_R (Eq. 5): the speed with both sides at duty 1;
- s_theta (Eq. 6): the spin rate with one side at full duty and the other stopped, the mean of
  the two directions (the report's 132 deg/s from 130 and 134);
- s_d (Eq. 5): least squares of the speeds at unequal duties (``open_loop.DECAY_INNER_DUTIES``);
- the dead band (Eq. 8): the lowest duty that starts the twin from rest;
- theta_0 (Eq. 21): the command-angle offset with which the twin cruises straight.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from calibration.fit.measurements import Measurements
from calibration.fit.section3_runs import TwinFloor, decay_rows, fit_speed_decay, start_duty, straight_theta0_deg
from controller.params import MotionParams, Params

DEAD_BAND_SEARCH = (0.3, 0.9)
"""Duties the dead band is searched between."""


@dataclass(frozen=True)
class TwinMotion:
    """Eq. 5-8 and Eq. 21's theta_0 as the twin shows them."""

    speed_full_mps: float
    speed_decay: float
    yaw_rate_full_dps: float
    dead_band_duty: float
    theta0_deg: float
    decay_rows: np.ndarray
    """(d_L, d_R, speed m/s) of the runs s_d is fitted to."""

    def apply(self, params: Params) -> Params:
        """``params`` with these motion constants and theta_0."""
        motion = MotionParams(self.speed_full_mps, self.speed_decay, self.yaw_rate_full_dps, self.dead_band_duty)
        steering = dataclasses.replace(params.steering, theta0_deg=self.theta0_deg)
        return dataclasses.replace(params, motion=motion, steering=steering)


def measure_twin_motion(floor: TwinFloor, measurements: Measurements, params: Params) -> TwinMotion:
    """Run Section III's experiments on ``floor`` and read off the controller's constants."""
    s_r = floor.drive(1.0, 1.0).speed_mps
    s_theta = 0.5 * (floor.drive(0.0, 1.0).yaw_rate_dps - floor.drive(1.0, 0.0).yaw_rate_dps)
    rows = decay_rows(floor)
    c = measurements.straight_correction
    theta0 = straight_theta0_deg(floor, params.steering, (c.theta0_deg - c.sigma_deg, c.theta0_deg + c.sigma_deg))
    return TwinMotion(
        speed_full_mps=s_r,
        speed_decay=fit_speed_decay(s_r, rows),
        yaw_rate_full_dps=s_theta,
        dead_band_duty=start_duty(floor, *DEAD_BAND_SEARCH),
        theta0_deg=max(-90.0, min(90.0, theta0)),
        decay_rows=rows,
    )
