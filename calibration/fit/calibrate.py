"""``twin calibrate``: fit the twin to a car's measurements, then the controller to the twin.

1. The twin's physical parameters (``physics_fit``): least squares of the straight runs,
   the spins and theta_0 against the measurements, and of the yaw rate of each recorded run
   (``[[run]]``, ``run_fit``) against the twin driven through its logged duties, and, when a run gives its
   overhead-video track, of the replayed follower's position against it; on request the camera's pair
   timing (``pair_lag_s``) too. ``joint_parts`` reports each part's residual against its target.
2. The controller's motion constants (``controller_fit``): s_R, s_d, s_theta, the dead band
   and theta_0, measured on the fitted twin as Sections III-IV define them.
3. The camera constants (``twin_camera``): Eq. 13-14 fitted to renders of the ball.

The result is one params file (the controller's tables with the fitted constants, and the
twin's ``[twin]`` table; ``controller.params.load_params`` and ``twin.sim.chassis_params.load_chassis``
each read their part) and the table of every measurement against the fitted twin.
"""
from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from calibration.fit.ball_renders import TwinCamera, measure_twin_camera
from calibration.fit.controller_fit import TwinMotion, measure_twin_motion
from calibration.fit.joint_parts import JointParts, joint_parts
from calibration.fit.measurements import Measurements
from calibration.fit.physics_fit import PAIR_LAG, RUN_FITTED, PhysicsFit, fit_physics
from calibration.fit.run_fit import load_series, series_bins
from calibration.fit.section3_runs import TwinFloor
from calibration.fit.target_table import Row, finite_or_none, table_rows
from controller.params import Params, params_to_dict
from twin.sim.chassis_params import ChassisParams, params_text

MAX_EVALUATIONS = 100
"""Twin evaluations the physical fit may spend (each about ten open-loop runs, 0.3 s)."""


@dataclass(frozen=True)
class Calibration:
    physics: ChassisParams
    """The fitted twin: the ``[twin]`` table."""
    params: Params
    """The controller with the motion, camera and theta_0 constants measured on the fitted twin."""
    fit: PhysicsFit
    motion: TwinMotion
    camera: TwinCamera
    rows: list[Row]
    wall_s: float
    run_bins: dict[str, list[dict]]
    """Each recorded run's table by duty pair (``replay_duties.duty_bins``) against the fitted twin."""
    parts: Optional[JointParts] = None
    """Each part's residual: Section III's speeds and spins, each run's per-frame yaw rate and video track."""

    def to_dict(self) -> dict:
        """Everything ``--report`` writes: the table, both parameter sets, the fit's cost."""
        return {
            "wall_s": self.wall_s,
            "fit": {"cost": self.fit.cost, "evaluations": self.fit.evaluations, "pair_lag_s": self.fit.pair_lag_s,
                    "sigma": {name: finite_or_none(float(v)) for name, v in self.fit.sigma.items()},
                    "interval_95": {name: finite_or_none(float(v)) for name, v in self.fit.interval_95.items()}},
            "table": [row.to_dict() for row in self.rows],
            "twin": dataclasses.asdict(self.physics),
            "controller": params_to_dict(self.params),
            "speed_decay_runs": [dict(zip(("duty_left", "duty_right", "speed_mps"), map(float, r)))
                                 for r in self.motion.decay_rows],
            "runs": {name: [{key: finite_or_none(v) if isinstance(v, float) else v for key, v in row.items()}
                            for row in bins] for name, bins in self.run_bins.items()},
            "camera": {"images": self.camera.fit.used, "skipped": list(self.camera.fit.skipped),
                       "angle_rms_deg": self.camera.fit.angle_rms_deg, "range_rms_m": self.camera.fit.range_rms_m},
            "parts": None if self.parts is None else self.parts.to_dict(),
        }


def calibrate(measurements: Measurements, base: Params, start: ChassisParams, *,
              progress: bool = False, seed: int = 0, pair_lag_s: float = 0.0, fit_pair_lag: bool = False,
              max_evaluations: int = MAX_EVALUATIONS) -> Calibration:
    """Fit the twin to ``measurements`` (and its recorded runs) from ``start``, then measure the controller's
    constants on it. The runs are driven with the camera's ``pair_lag_s``, or from it when ``fit_pair_lag``."""
    from tqdm import tqdm

    began = time.perf_counter()
    series = tuple(load_series(run, base.perception) for run in measurements.run)
    fitted = RUN_FITTED + (PAIR_LAG,) if fit_pair_lag else None
    with tqdm(total=max_evaluations + 2, desc="calibrate", unit="step", disable=not progress, leave=False) as bar:
        fit = fit_physics(measurements, start, base.steering, fitted=fitted, series=series, pair_lag_s=pair_lag_s,
                          max_evaluations=max_evaluations, on_evaluation=lambda: bar.update(1))
        bar.n = max_evaluations
        bar.set_postfix_str("controller's constants")
        motion = measure_twin_motion(TwinFloor(fit.physics), measurements, base)
        bar.update(1)
        bar.set_postfix_str("camera")
        camera = measure_twin_camera(base.perception, seed)
        bar.update(1)
    f = camera.fit
    perception = dataclasses.replace(base.perception, alpha_x_deg_per_pct=f.alpha_x_deg_per_pct,
                                     beta0_deg=f.beta0_deg, range_const_m=f.range_const_m)
    params = motion.apply(dataclasses.replace(base, perception=perception))
    rows = table_rows(measurements, fit.observation, motion, camera)
    run_bins = {run.name: series_bins(run, rates) for run, rates in zip(series, fit.observation.runs)}
    return Calibration(fit.physics, params, fit, motion, camera, rows, time.perf_counter() - began, run_bins,
                       joint_parts(measurements, fit.observation, series))


def write_params_file(path: str | Path, params: Params, physics: ChassisParams, header: Optional[str] = None) -> Path:
    """Write ``twin.sim.chassis_params.params_text`` to ``path``."""
    path = Path(path)
    path.write_text(params_text(params, physics, header), encoding="utf-8")
    return path


def write_report(path: str | Path, calibration: Calibration) -> Path:
    """Write the calibration's JSON report."""
    path = Path(path)
    path.write_text(json.dumps(calibration.to_dict(), indent=2) + "\n", encoding="utf-8")
    return path
