"""The calibration's benchmark: wall time and twin evaluations of ``twin calibrate``, and the fidelity targets.

    python -m calibration.bench

The goal is under 60 s of wall time for the default calibration (Section III and the two 2019 runs) on
this machine. The second table is the fidelity target of the recorded runs: in every duty bin with at
least 10 real frame pairs the fitted twin's yaw rate within 15 % of the real car's (the default fit's).
"""
from __future__ import annotations

import dataclasses

from twin.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from pathlib import Path

from calibration.calibrate import MAX_EVALUATIONS, Calibration, calibrate
from calibration.measurements import load_measurements
from calibration.replay_duties import bins_verdict
from controller.params import preset
from twin.physics_params import FollowerPhysics, load_physics, model_physics

GOAL_S = 60.0
SECTION3 = Path(__file__).with_name("twin_section3.toml")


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


def _bin_row(run: str, b: dict) -> str:
    verdict = ("yes" if b["within_true"] else "NO") if b["judged"] else "- (under 10 frames)"
    return (f"| {run:<28} | {b['duty_left_median']:4.2f} / {b['duty_right_median']:4.2f} | {b['real_frames']:6d} | "
            f"{b['real_median_dps']:+10.1f} | {b['twin_true_median_dps']:+10.1f} | {verdict:<19} |")


def targets_table(result: Calibration) -> str:
    """The runs' duty bins against the fitted twin, and each run's verdict line."""
    lines = [f"| {'run (the fitted twin)':<28} | {'duties L/R':<11} | frames | real deg/s | twin deg/s | "
             f"{'within 15 %':<19} |", "|" + "|".join("-" * n for n in (30, 13, 8, 12, 12, 21)) + "|"]
    verdicts = []
    for run, bins in result.run_bins.items():
        lines += [_bin_row(run, b) for b in bins]
        verdicts.append(f"{run}: {bins_verdict(bins)}")
    return "\n".join(lines + verdicts)


def main() -> None:
    """Print the benchmark tables."""
    measurements = load_measurements()
    lines = [_row("twin calibrate (Section III and runs)", "wall s, evaluations, rows", "target"),
             _row("-" * 40, "-" * 26, "-" * 16)]
    results = []
    cases = [(label, measurements, start) for label, start in starts()]
    cases.append(("--no-runs, from twin_section3.toml", dataclasses.replace(measurements, run=()),
                  load_physics(SECTION3)))
    for label, measured, start in cases:
        result = calibrate(measured, preset("paper"), start)
        results.append(result)
        within = sum(row.within for row in result.rows)
        value = f"{result.wall_s:.1f} s, {result.fit.evaluations}/{MAX_EVALUATIONS}, {within}/{len(result.rows)}"
        lines.append(_row(label, value, f"< {GOAL_S:g} s"))
    print("\n".join(lines))
    print()
    print(targets_table(results[0]))


if __name__ == "__main__":
    main()
