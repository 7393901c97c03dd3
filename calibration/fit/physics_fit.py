"""Fit the twin's physical parameters to a car's measurements (Section III, recorded runs) with least squares.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/fit/physics_fit.py".
"""
from __future__ import annotations

import contextlib
import dataclasses
import io
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from mujoco import sysid

from calibration.fit.measurements import Measurements
from calibration.fit.run_fit import RunSeries, TwinRun, series_residuals, track_residuals, twin_run
from calibration.fit.section3_runs import TwinFloor, crossing_deg
from controller.params import SteeringParams
from twin.sim.chassis_params import ChassisParams
from twin.sim.fixed_duty_motion import Motion
from twin.sim.supply import DriveState, terminal_volts

FITTED = ("motor_constant_left_v_s_per_rad", "motor_constant_right_v_s_per_rad", "gear_coulomb_friction_nm",
          "front_axle_toe_deg")
RUN_FITTED = FITTED + ("tyre_friction",)
"""What is fitted when the measurements include recorded runs."""
PAIR_LAG = "pair_lag_s"
"""The camera's pair timing (``CameraConfig.pair_lag_s``), fitted with the runs on request: it moves the instants
the twin's heading is sampled at within the runs' odometry windows (the runs' rates); not Section III, and the
video track hardly (its positions are taken at their capture times)."""
PAIR_LAG_BOUND_S = (0.0, 0.09)
"""Its range: from 0 to just under the 2019 frames' shortest logged interval (0.1 s: ``CameraConfig``'s bound)."""
PAIR_LAG_STEP_S = 0.006
"""Its smallest finite-difference step: three of the physics' 2 ms steps (capture times are rounded to a step).
scipy's steps are relative to the parameter, so the fit's x is 1 + pair_lag_s / PAIR_LAG_BOUND_S[1], 1 to 2:
its steps are 6-12 ms over the whole range."""
UNEXPLAINED_SIGMA = 2.0
"""A twin more than this many of a measurement's sigmas off it does not explain that measurement."""
SPAN = 4.0
"""Each fitted parameter stays within this factor of its starting value..."""
SIGNED_BOUND = {"front_axle_toe_deg": 3.0}
"""...but these, which may be zero or negative, within +- this of zero (a toe of 3 deg would be seen)."""
SIGNED_STEP = 0.05
"""Finite-difference step of the signed parameters, relative to their value (scipy's ``diff_step``: 5 % of the toe)."""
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


def static_friction_nm(physics: ChassisParams, start_duty: float) -> float:
    """The gearbox static friction that a mean motor just overcomes from rest at ``start_duty`` (all four stalled).

    The gearboxes are one part, the motors differ: the stronger side starts a little below
    ``start_duty``, the weaker a little above, as a car whose sides differ does.
    """
    volts = terminal_volts(physics.supply, physics.motor_resistance_ohm, [start_duty] * 4, [0.0] * 4, DriveState())
    mean_k = 0.5 * (physics.motor_constant_left_v_s_per_rad + physics.motor_constant_right_v_s_per_rad)
    return mean_k * volts[0] / physics.motor_resistance_ohm


def with_dead_band(physics: ChassisParams, start_duty: Optional[float]) -> ChassisParams:
    """``physics`` with the static friction of ``start_duty`` (unchanged without one)."""
    if start_duty is None:
        return physics
    static = max(static_friction_nm(physics, start_duty), physics.gear_coulomb_friction_nm)
    return dataclasses.replace(physics, gear_static_friction_nm=static)


@dataclass(frozen=True)
class Observation:
    """The twin's side of every measurement, for one set of parameters."""

    physics: ChassisParams
    straight: tuple[Motion, ...]
    spin: tuple[Motion, ...]
    theta0_deg: float
    """Zero crossing of the cruise yaw rate between theta_0 -/+ sigma (Eq. 21)."""
    runs: tuple[np.ndarray, ...] = ()
    """The twin's true yaw rate per frame of each recorded run (``run_fit.TwinRun.rate_dps``), in the runs' order."""
    twin_runs: tuple[TwinRun, ...] = ()
    """The twin driven through each run (its rates are ``runs``; its positions meet the video tracks)."""
    pair_lag_s: float = 0.0
    """The camera's pair timing the runs were driven with."""


def observe(physics: ChassisParams, measurements: Measurements, steering: SteeringParams,
            series: Sequence[RunSeries] = (), pair_lag_s: float = 0.0) -> Observation:
    """Run every measurement's experiment on the twin, and drive it through each run's duties (frames captured
    with ``pair_lag_s``)."""
    floor = TwinFloor(physics)
    straight = tuple(floor.drive(s.duty, s.duty) for s in measurements.straight)
    spin = tuple(floor.drive(s.duty_left, s.duty_right) for s in measurements.spin)
    c = measurements.straight_correction
    low, high = c.theta0_deg - c.sigma_deg, c.theta0_deg + c.sigma_deg
    theta0 = crossing_deg(low, floor.cruise_yaw_rate_dps(low, steering),
                          high, floor.cruise_yaw_rate_dps(high, steering))
    driven = tuple(twin_run(run, physics, pair_lag_s=pair_lag_s) for run in series)
    return Observation(physics, straight, spin, theta0, tuple(d.rate_dps for d in driven), driven, pair_lag_s)


def residual_names(measurements: Measurements) -> list[str]:
    """What each entry of ``residuals`` compares, in its order."""
    return ([f"speed at duty {s.duty:g}" for s in measurements.straight]
            + [f"spin at duties {s.duty_left:g} / {s.duty_right:g}" for s in measurements.spin] + ["theta_0"])


def residuals(observation: Observation, measurements: Measurements) -> np.ndarray:
    """(twin - measured) / sigma for every straight run, spin and theta_0 (``residual_names``' order)."""
    out = [(o.speed_mps - s.speed_mps) / s.sigma_mps for o, s in zip(observation.straight, measurements.straight)]
    out += [(o.yaw_rate_dps - s.yaw_rate_dps) / s.sigma_dps for o, s in zip(observation.spin, measurements.spin)]
    c = measurements.straight_correction
    theta0 = min(max(observation.theta0_deg, -90.0), 90.0)  # Eq. 21 clips the command angle
    out.append((theta0 - c.theta0_deg) / c.sigma_deg)
    return np.array(out)


@dataclass(frozen=True)
class PhysicsFit:
    physics: ChassisParams
    observation: Observation
    """The twin at the fitted parameters."""
    sigma: dict[str, float]
    """One-sigma uncertainty of each fitted parameter from the measurements' sigmas
    (inverse of J^T J at the solution; inf where the measurements do not constrain it)."""
    interval_95: dict[str, float]
    """Half-width of each parameter's 95 % interval from the residuals' own scatter
    (``sysid.calculate_intervals``: the stated sigmas scaled by how well the twin actually fits)."""
    cost: float
    """Half the sum of squared residuals."""
    evaluations: int
    message: str
    """Why the optimiser stopped (scipy's words)."""
    residuals: tuple[float, ...]
    """(twin - measured) / sigma of Section III at the fitted parameters, in the order of ``residuals``."""
    series: tuple[RunSeries, ...] = ()
    """The recorded runs fitted with Section III (their twin rates: ``observation.runs``)."""

    @property
    def pair_lag_s(self) -> float:
        """The camera's pair timing at the solution (fitted, or as given)."""
        return self.observation.pair_lag_s

    def unexplained(self, measurements: Measurements) -> list[str]:
        """The measurements more than ``UNEXPLAINED_SIGMA`` of their sigmas from the fitted twin."""
        return [name for name, r in zip(residual_names(measurements), self.residuals) if abs(r) > UNEXPLAINED_SIGMA]


def fit_physics(measurements: Measurements, start: ChassisParams, steering: SteeringParams, *,
                fitted: Optional[Sequence[str]] = None, series: Sequence[RunSeries] = (), pair_lag_s: float = 0.0,
                max_evaluations: int = 100, on_evaluation: Callable[[], None] = lambda: None) -> PhysicsFit:
    """Least-squares physical parameters; ``on_evaluation`` is called after each twin evaluation (progress).

    ``series`` are the measurements' recorded runs, loaded (``run_fit.load_series``); ``fitted``
    defaults to ``FITTED``, or ``RUN_FITTED`` with runs. ``max_evaluations`` bounds the twin
    evaluations, those of the finite-difference Jacobian included (scipy's ``max_nfev`` counts one per
    step: each step costs 1 + len(fitted)). ``pair_lag_s`` is the camera's pair timing the runs are driven
    with, or the start of its fit when ``fitted`` holds ``PAIR_LAG`` (which needs runs).
    """
    fitted = tuple(fitted if fitted is not None else (RUN_FITTED if series else FITTED))
    series = tuple(series)
    if PAIR_LAG in fitted and not series:
        raise ValueError(f"{PAIR_LAG}: fitted only with recorded runs ([[run]]): Section III has no frames")
    start_duty = start_duty_of(measurements)
    signed = np.array([name in SIGNED_BOUND for name in fitted])
    bound = np.array([SIGNED_BOUND.get(name, 0.0) for name in fitted])
    starts = [0.0 if name == PAIR_LAG else getattr(start, name) for name in fitted]
    # x is value / start for the positive parameters and the value itself for the signed ones
    scale = np.array([1.0 if s else value for value, s in zip(starts, signed)])
    offset = np.zeros(len(fitted))
    x0 = np.where(signed, np.clip(starts, -bound, bound), 1.0)
    lower, upper = np.where(signed, -bound, 1.0 / SPAN), np.where(signed, bound, SPAN)
    steps = np.where(signed, SIGNED_STEP, 0.01)
    if PAIR_LAG in fitted:  # value = (x - 1) x the top of its range; a start at a bound is moved one step inside
        k, top = fitted.index(PAIR_LAG), PAIR_LAG_BOUND_S[1]
        scale[k], offset[k], steps[k] = top, -top, PAIR_LAG_STEP_S / top
        lower[k], upper[k] = 1.0 + PAIR_LAG_BOUND_S[0] / top, 2.0
        x0[k] = np.clip(1.0 + pair_lag_s / top, lower[k] + steps[k], upper[k] - steps[k])
    parameters = sysid.ParameterDict({name: sysid.Parameter(name, x, lo, hi)
                                      for name, x, lo, hi in zip(fitted, x0, lower, upper)})
    seen: dict[bytes, Observation] = {}

    def observe_at(x: np.ndarray) -> Observation:
        values = {name: float(v) for name, v in zip(fitted, offset + x * scale)}
        lag = values.pop(PAIR_LAG, pair_lag_s)
        trial = with_dead_band(dataclasses.replace(start, **values), start_duty)
        return observe(trial, measurements, steering, series, lag)

    def all_residuals(observation: Observation) -> list[np.ndarray]:
        return ([residuals(observation, measurements)]
                + [series_residuals(run, rates) for run, rates in zip(series, observation.runs)]
                + [track_residuals(run, driven) for run, driven in zip(series, observation.twin_runs)
                   if run.track is not None])

    def residual_fn(x: np.ndarray, _: sysid.ParameterDict) -> tuple[list[np.ndarray], list, list]:
        observation = observe_at(x)
        seen[x.tobytes()] = observation
        on_evaluation()
        return all_residuals(observation), [], []

    with contextlib.redirect_stdout(io.StringIO()):  # the scipy backend prints every iteration
        _, sol = sysid.optimize(parameters, residual_fn, optimizer="scipy", verbose=False,
                                max_iters=max(1, max_evaluations // (len(fitted) + 1)),
                                diff_step=steps, x_scale=1.0, xtol=1e-4, ftol=1e-6)
    best = seen.get(sol.x.tobytes()) or observe_at(sol.x)
    _, intervals = sysid.calculate_intervals(all_residuals(best), sol.jac)
    return PhysicsFit(best.physics, best, dict(zip(fitted, _sigma(sol.jac) * scale)),
                      dict(zip(fitted, np.asarray(intervals) * scale)), float(sol.cost), len(seen),
                      sol.message, tuple(map(float, residuals(best, measurements))), series)


def _sigma(jacobian: np.ndarray) -> np.ndarray:
    """sqrt(diag((J^T J)^-1)); the residuals are already in units of their sigmas."""
    try:
        return np.sqrt(np.diag(np.linalg.inv(jacobian.T @ jacobian)))
    except np.linalg.LinAlgError:
        return np.full(jacobian.shape[1], np.inf)
