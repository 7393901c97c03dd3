"""Open-loop runs of the twin on its floor: the stopwatch experiments of Section III.

Every measurement of a car is a run at fixed duties from rest (``twin.sim.fixed_duty_motion.measure_motion``):
straight runs, spins, unequal duties (Eq. 5's decay), the duties Eq. 21 gives at
theta = 0 (theta_0 drives the car straight) and the lowest duty that starts it (Eq. 8).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from controller.motion import rates
from controller.params import SteeringParams
from controller.steering import steer
from twin.sim.chassis_params import ChassisParams
from twin.sim.fixed_duty_motion import SETTLE_S, STILL_MPS, Motion, measure_motion
from twin.sim.physics import TwinPhysics
from twin.sim.world import WorldOptions

MEASURE_S = 1.5
"""The steady window, the stopwatch's."""
CRUISE_RANGE_M = 10.0
"""A far leader: Eq. 21's throttle is at full duty, so theta_0 is tested at d_t = 1."""
DECAY_INNER_DUTIES = (0.9, 0.8, 0.7, 0.6)
"""Eq. 5's runs: the outer side at 1.0, the inner one at these duties (both sides above the dead band, Eq. 8)."""


class TwinFloor:
    """The twin with given physical parameters, ready for open-loop runs."""

    def __init__(self, physics: ChassisParams, *, settle_s: float = SETTLE_S, measure_s: float = MEASURE_S,
                 world_physics: str = "default") -> None:
        """``world_physics``: the solver settings (``WorldOptions.physics``: ``default`` or ``fast``)."""
        self.physics = physics
        self.twin = TwinPhysics.from_world(WorldOptions(chassis=physics, physics=world_physics))
        self.settle_s, self.measure_s = settle_s, measure_s

    def drive(self, duty_left: float, duty_right: float) -> Motion:
        """Steady motion at these duties, from rest."""
        return measure_motion(self.twin, duty_left, duty_right, settle_s=self.settle_s, measure_s=self.measure_s)

    def cruise_yaw_rate_dps(self, theta0_deg: float, steering: SteeringParams) -> float:
        """Yaw rate at the duties Eq. 21 commands for a far leader dead ahead with this theta_0."""
        duties = steer(CRUISE_RANGE_M, 0.0, dataclasses.replace(steering, theta0_deg=theta0_deg))
        return self.drive(duties.duty_left, duties.duty_right).yaw_rate_dps


def crossing_deg(low_deg: float, low_rate: float, high_deg: float, high_rate: float) -> float:
    """Where the line through (low, low_rate) and (high, high_rate) crosses zero yaw rate."""
    if low_rate == high_rate:
        return math.inf if low_rate > 0 else -math.inf
    return low_deg + (high_deg - low_deg) * low_rate / (low_rate - high_rate)


def straight_theta0_deg(floor: TwinFloor, steering: SteeringParams, bracket_deg: tuple[float, float],
                        *, tolerance_deg: float = 0.25, iterations: int = 4) -> float:
    """The theta_0 that drives the twin straight (Eq. 21), by the secant method from ``bracket_deg``."""
    a, b = bracket_deg
    rate_a, rate_b = floor.cruise_yaw_rate_dps(a, steering), floor.cruise_yaw_rate_dps(b, steering)
    for _ in range(iterations):
        c = crossing_deg(a, rate_a, b, rate_b)
        if not math.isfinite(c) or abs(c - b) < tolerance_deg:
            return c
        a, rate_a, b, rate_b = b, rate_b, c, floor.cruise_yaw_rate_dps(c, steering)
    return crossing_deg(a, rate_a, b, rate_b)


def decay_rows(floor: TwinFloor, inner_duties: Sequence[float] = DECAY_INNER_DUTIES) -> np.ndarray:
    """(d_L, d_R, speed) of Eq. 5's runs, each inner duty on the left and on the right."""
    rows = []
    for inner in inner_duties:
        for left, right in ((inner, 1.0), (1.0, inner)):
            rows.append((left, right, floor.drive(left, right).speed_mps))
    return np.array(rows)


def fit_speed_decay(speed_full_mps: float, rows: np.ndarray) -> float:
    """Eq. 5's s_d: least squares of the speeds, s_R fixed at the straight speed at duty 1."""
    left, right, speed = rows.T

    def residuals(x: np.ndarray) -> np.ndarray:
        range_rate, _ = rates(speed_full_mps, x[0], 0.0, left, right)
        return -range_rate - speed

    return float(least_squares(residuals, [1.0], bounds=([0.0], [50.0])).x[0])


def start_duty(floor: TwinFloor, low: float, high: float, *, moving_mps: float = STILL_MPS,
               tolerance: float = 0.0025) -> float:
    """The lowest duty (both sides) at which the twin moves off from rest (Eq. 8's dead band), by bisection."""
    if floor.drive(high, high).speed_mps < moving_mps:
        return high
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        if floor.drive(middle, middle).speed_mps < moving_mps:
            low = middle
        else:
            high = middle
    return high
