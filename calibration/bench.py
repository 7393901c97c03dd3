"""The calibration's benchmark: wall time and twin evaluations of ``twin calibrate``.

    python -m calibration.bench

The issue's goal is under 60 s of wall time for the default calibration on this machine.
Then the domain gap: the twin's closed-loop frames against the recorded runs'
(``calibration.domain_gap``).
"""
from __future__ import annotations

import dataclasses

from twin.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from calibration.calibrate import MAX_EVALUATIONS, calibrate
from calibration.domain_gap import domain_gap
from calibration.measurements import load_measurements
from controller.params import preset
from twin.physics_params import FollowerPhysics, model_physics

GOAL_S = 60.0


def starts() -> list[tuple[str, FollowerPhysics]]:
    """The model's defaults, and a start as far off as a user's car may be (motors 15 % weak, twice the friction, no toe)."""
    defaults = model_physics()
    far = dataclasses.replace(
        defaults,
        motor_constant_left_v_s_per_rad=1.15 * defaults.motor_constant_left_v_s_per_rad,
        motor_constant_right_v_s_per_rad=1.15 * defaults.motor_constant_right_v_s_per_rad,
        gear_coulomb_friction_nm=2.0 * defaults.gear_coulomb_friction_nm,
        front_axle_toe_deg=0.0)
    return [("from the model's defaults", defaults), ("from a start 15 % / 2x off", far)]


def _row(label: str, value: str, target: str) -> str:
    return f"| {label:<40} | {value:>26} | {target:<16} |"


def main() -> None:
    """Print the benchmark table."""
    measurements = load_measurements()
    lines = [_row("twin calibrate (Section III defaults)", "wall s, evaluations, rows", "target"),
             _row("-" * 40, "-" * 26, "-" * 16)]
    for label, start in starts():
        result = calibrate(measurements, preset("paper"), start)
        within = sum(row.within for row in result.rows)
        value = f"{result.wall_s:.1f} s, {result.fit.evaluations}/{MAX_EVALUATIONS}, {within}/{len(result.rows)}"
        lines.append(_row(label, value, f"< {GOAL_S:g} s"))
    print("\n".join(lines))
    print("\nDomain gap: the recorded runs' frames against the twin's closed loop (seed 0, paper)\n")
    print(domain_gap())


if __name__ == "__main__":
    main()
