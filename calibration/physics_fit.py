"""Fit the twin's physical parameters to a car's measurements (Section III) with least squares.

Each evaluation compiles the twin with trial parameters and runs the experiment behind
each measurement (``calibration.open_loop``): the straight runs, the spins and the two
cruises at theta_0 -/+ its uncertainty, whose zero crossing is the twin's theta_0. The
residuals are (twin - measured) / sigma; ``scipy.optimize.least_squares`` (trust region,
finite differences of 1 % on each parameter) minimises them.

What is fitted and why (``models/follower/README.md``, "How faithful"):
- the two sides' motor constants: the speeds, the spins and theta_0;
- the gearbox's running (Coulomb) friction: the ratio of the speeds at duty 0.6 and 1.0;
- the front axle's toe: theta_0, which the motors alone cannot give together with the spins
  (the spins say the left side is the stronger, theta_0 says the right is the faster).
The tyres' grip is not fitted: for the report's car the four explain every measurement and
Section III cannot determine it, and a least-squares step in it stalls (its Jacobian column is
mostly the noise of the spins' slip). Where the four leave a measurement unexplained
(``PhysicsFit.unexplained``) ``twin calibrate`` says so and what to try.
The gearbox's static friction is not fitted but solved for: the dead band of the
measurements (no motion at the highest still duty, motion at the next) puts the start
between them, where a mean motor's torque at rest, through the sagging battery, equals it. The battery, the L293D and the motor resistance keep their datasheet values.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from calibration.measurements import Measurements
from calibration.open_loop import TwinFloor, crossing_deg
from controller.params import SteeringParams
from twin.supply import DriveState, terminal_volts
from twin.physics_params import FollowerPhysics
from twin.open_loop import Motion

FITTED = ("motor_constant_left_v_s_per_rad", "motor_constant_right_v_s_per_rad", "gear_coulomb_friction_nm",
          "front_axle_toe_deg")
UNEXPLAINED_SIGMA = 2.0
"""A twin more than this many of a measurement's sigmas off it does not explain that measurement."""
SPAN = 4.0
"""Each fitted parameter stays within this factor of its starting value..."""
SIGNED_BOUND = {"front_axle_toe_deg": 3.0}
"""...but these, which may be zero or negative, within +- this of zero (a toe of 3 deg would be seen)."""
SIGNED_STEP = 0.05
"""Finite-difference step of the signed parameters, in their units (0.05 deg of toe)."""
START_MARGIN = 0.025
"""With no moving run above the highest still duty, the start is put this much above it."""


def start_duty_of(measurements: Measurements) -> Optional[float]:
    """Where the measurements put the dead band's edge: between the highest still duty and the next moving one."""
    still = [s.duty for s in measurements.straight if s.speed_mps == 0.0]
    if not still:
        return None
    edge = max(still)
    moving = [s.duty for s in measurements.straight if s.speed_mps > 0.0 and s.duty > edge]
    return 0.5 * (edge + min(moving)) if moving else edge + START_MARGIN


def static_friction_nm(physics: FollowerPhysics, start_duty: float) -> float:
    """The gearbox static friction that a mean motor just overcomes from rest at ``start_duty`` (all four stalled).

    The gearboxes are one part, the motors differ: the stronger side starts a little below
    ``start_duty``, the weaker a little above, as a car whose sides differ does.
    """
    volts = terminal_volts(physics.supply, physics.motor_resistance_ohm, [start_duty] * 4, [0.0] * 4, DriveState())
    mean_k = 0.5 * (physics.motor_constant_left_v_s_per_rad + physics.motor_constant_right_v_s_per_rad)
    return mean_k * volts[0] / physics.motor_resistance_ohm


def with_dead_band(physics: FollowerPhysics, start_duty: Optional[float]) -> FollowerPhysics:
    """``physics`` with the static friction of ``start_duty`` (unchanged without one)."""
    if start_duty is None:
        return physics
    static = max(static_friction_nm(physics, start_duty), physics.gear_coulomb_friction_nm)
    return dataclasses.replace(physics, gear_static_friction_nm=static)


@dataclass(frozen=True)
class Observation:
    """The twin's side of every measurement, for one set of parameters."""

    physics: FollowerPhysics
    straight: tuple[Motion, ...]
    spin: tuple[Motion, ...]
    theta0_deg: float
    """Zero crossing of the cruise yaw rate between theta_0 -/+ sigma (Eq. 21)."""


def observe(physics: FollowerPhysics, measurements: Measurements, steering: SteeringParams) -> Observation:
    """Run every measurement's experiment on the twin."""
    floor = TwinFloor(physics)
    straight = tuple(floor.drive(s.duty, s.duty) for s in measurements.straight)
    spin = tuple(floor.drive(s.duty_left, s.duty_right) for s in measurements.spin)
    c = measurements.straight_correction
    low, high = c.theta0_deg - c.sigma_deg, c.theta0_deg + c.sigma_deg
    theta0 = crossing_deg(low, floor.cruise_yaw_rate_dps(low, steering), high, floor.cruise_yaw_rate_dps(high, steering))
    return Observation(physics, straight, spin, theta0)


def residual_names(measurements: Measurements) -> list[str]:
    """What each entry of ``residuals`` compares, in its order."""
    return ([f"speed at duty {s.duty:g}" for s in measurements.straight]
            + [f"spin at duties {s.duty_left:g} / {s.duty_right:g}" for s in measurements.spin] + ["theta_0"])


def residuals(observation: Observation, measurements: Measurements) -> np.ndarray:
    """(twin - measured) / sigma for every straight run, spin and theta_0."""
    out = [(o.speed_mps - s.speed_mps) / s.sigma_mps for o, s in zip(observation.straight, measurements.straight)]
    out += [(o.yaw_rate_dps - s.yaw_rate_dps) / s.sigma_dps for o, s in zip(observation.spin, measurements.spin)]
    c = measurements.straight_correction
    theta0 = min(max(observation.theta0_deg, -90.0), 90.0)  # Eq. 21 clips the command angle
    out.append((theta0 - c.theta0_deg) / c.sigma_deg)
    return np.array(out)


@dataclass(frozen=True)
class PhysicsFit:
    physics: FollowerPhysics
    observation: Observation
    """The twin at the fitted parameters."""
    sigma: dict[str, float]
    """One-sigma uncertainty of each fitted parameter from the measurements' sigmas
    (inverse of J^T J at the solution; inf where the measurements do not constrain it)."""
    cost: float
    """Half the sum of squared residuals."""
    evaluations: int
    message: str
    """Why the optimiser stopped (scipy's words)."""
    residuals: tuple[float, ...]
    """(twin - measured) / sigma at the fitted parameters, in the order of ``residuals``."""

    def unexplained(self, measurements: Measurements) -> list[str]:
        """The measurements more than ``UNEXPLAINED_SIGMA`` of their sigmas from the fitted twin."""
        return [name for name, r in zip(residual_names(measurements), self.residuals) if abs(r) > UNEXPLAINED_SIGMA]


def fit_physics(measurements: Measurements, start: FollowerPhysics, steering: SteeringParams, *,
                fitted: Sequence[str] = FITTED, max_evaluations: int = 100,
                on_evaluation: Callable[[], None] = lambda: None) -> PhysicsFit:
    """Least-squares physical parameters; ``on_evaluation`` is called after each twin evaluation (progress).

    ``max_evaluations`` bounds the twin evaluations, those of the finite-difference Jacobian
    included (scipy's ``max_nfev`` counts one per step: each step costs 1 + len(fitted)).
    """
    start_duty = start_duty_of(measurements)
    signed = np.array([name in SIGNED_BOUND for name in fitted])
    bound = np.array([SIGNED_BOUND.get(name, 0.0) for name in fitted])
    # x is value / start for the positive parameters and the value itself for the signed ones
    scale = np.array([1.0 if s else getattr(start, name) for name, s in zip(fitted, signed)])
    x0 = np.where(signed, np.clip([getattr(start, name) for name in fitted], -bound, bound), 1.0)
    seen: dict[bytes, Observation] = {}

    def physics_at(x: np.ndarray) -> FollowerPhysics:
        trial = dataclasses.replace(start, **{name: float(v) for name, v in zip(fitted, x * scale)})
        return with_dead_band(trial, start_duty)

    def fun(x: np.ndarray) -> np.ndarray:
        observation = observe(physics_at(x), measurements, steering)
        seen[x.tobytes()] = observation
        on_evaluation()
        return residuals(observation, measurements)

    lower, upper = np.where(signed, -bound, 1.0 / SPAN), np.where(signed, bound, SPAN)
    sol = least_squares(fun, x0, bounds=(lower, upper), diff_step=np.where(signed, SIGNED_STEP, 0.01), x_scale=1.0,
                        max_nfev=max(1, max_evaluations // (len(fitted) + 1)), xtol=1e-4, ftol=1e-6)
    best = seen.get(sol.x.tobytes()) or observe(physics_at(sol.x), measurements, steering)
    return PhysicsFit(best.physics, best, dict(zip(fitted, _sigma(sol.jac) * scale)), float(sol.cost), len(seen),
                      sol.message, tuple(map(float, residuals(best, measurements))))


def _sigma(jacobian: np.ndarray) -> np.ndarray:
    """sqrt(diag((J^T J)^-1)); the residuals are already in units of their sigmas."""
    try:
        return np.sqrt(np.diag(np.linalg.inv(jacobian.T @ jacobian)))
    except np.linalg.LinAlgError:
        return np.full(jacobian.shape[1], np.inf)
