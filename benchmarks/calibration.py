"""The calibration's benchmark: wall time and twin evaluations of ``twin calibrate``, the recorded runs'
fidelity targets, and the twin's open-loop runs against Section III's measurements (``measurements_2019.toml``).

    python -m benchmarks.calibration

The goal is under 60 s of wall time for the default calibration (Section III and the two 2019 runs) on
this machine; ``--no-runs`` from ``twin_section3.toml`` is timed too. The runs' rows are the fidelity
target against the default fit: in every duty bin with at least 10 real frame pairs the twin's yaw rate
within 15 % of the real car's. The open-loop rows measure each straight run and spin of the measurements
file with the supply solved every ``SUPPLY_BLOCK_STEPS`` and, as before blocks, every step: the two must
agree within 0.5 %.
Then the domain gap: the twin's closed-loop frames against the recorded runs'
(``calibration.runs.domain_gap``).
"""
from __future__ import annotations

import dataclasses

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from benchmarks.table import publish, table_head, table_row  # noqa: E402
from calibration.fit.calibrate import MAX_EVALUATIONS, Calibration, calibrate  # noqa: E402
from calibration.fit.measurements import DEFAULT_MEASUREMENTS, Measurements, load_measurements  # noqa: E402
from calibration.runs.domain_gap import domain_gap  # noqa: E402
from calibration.runs.replay_duties import TOLERANCE_FRAC, bins_verdict  # noqa: E402
from controller.params import preset  # noqa: E402
from twin.sim.chassis_params import ChassisParams, load_chassis, model_chassis  # noqa: E402
from twin.sim.fixed_duty_motion import measure_motion  # noqa: E402
from twin.sim.physics import SUPPLY_BLOCK_STEPS, TwinPhysics  # noqa: E402

GOAL_S = 60.0
SECTION3 = DEFAULT_MEASUREMENTS.with_name("twin_section3.toml")


def starts() -> list[tuple[str, ChassisParams]]:
    """The model's defaults, and a start as far off as a user's car may be (motors 15 % weak, twice the friction,
    no toe)."""
    defaults = model_chassis()
    far = dataclasses.replace(
        defaults,
        motor_constant_left_v_s_per_rad=1.15 * defaults.motor_constant_left_v_s_per_rad,
        motor_constant_right_v_s_per_rad=1.15 * defaults.motor_constant_right_v_s_per_rad,
        gear_coulomb_friction_nm=2.0 * defaults.gear_coulomb_friction_nm,
        front_axle_toe_deg=0.0)
    return [("from the model's defaults", defaults), ("from a start 15 % / 2x off", far)]


def open_loop_rows(measurements: Measurements) -> list[tuple[str, str, float, float]]:
    """Section III's open-loop runs on the model's twin: (label, measured, with supply blocks, every step)."""
    runs = [(f"speed at duty {s.duty:g}", s.duty, s.duty, "speed_mps",
             f"{s.speed_mps:g} +- {s.sigma_mps:g} m/s") for s in measurements.straight]
    runs += [(f"spin, left {s.duty_left:g} / right {s.duty_right:g} (CCW +)", s.duty_left, s.duty_right,
              "yaw_rate_dps", f"{s.yaw_rate_dps:g} +- {s.sigma_dps:g} deg/s") for s in measurements.spin]
    physics = TwinPhysics.from_world()
    rows = []
    for label, left, right, what, measured in runs:
        physics.set_supply_block_steps(SUPPLY_BLOCK_STEPS)
        new = getattr(measure_motion(physics, left, right), what)
        physics.set_supply_block_steps(1)
        rows.append((label, measured, new, getattr(measure_motion(physics, left, right), what)))
    physics.set_supply_block_steps(SUPPLY_BLOCK_STEPS)
    return rows


def target_rows(result: Calibration) -> list[str]:
    """Each run's duty bins against the fitted twin's true rate, then the run's verdict line."""
    lines = table_head("recorded runs against the default fit", "real median (frames)")
    verdicts = []
    for run, bins in result.run_bins.items():
        for b in bins:
            verdict = ("yes" if b["within_true"] else "NO") if b["judged"] else "- (under 10)"
            lines.append(table_row(f"  {run} {b['duty_left_median']:.2f} / {b['duty_right_median']:.2f}",
                                   f"{b['twin_true_median_dps']:+.1f} deg/s",
                                   f"{b['real_median_dps']:+.1f} deg/s ({b['real_frames']})",
                                   f"{100 * TOLERANCE_FRAC:g} %: {verdict}"))
        verdicts.append(f"{run}: {bins_verdict(bins)}")
    return lines + verdicts


def main() -> None:
    """Print the benchmark tables."""
    measurements = load_measurements()
    lines = table_head("twin calibrate (Section III and the runs)", "evaluations, rows within")
    cases = [(label, measurements, start) for label, start in starts()]
    cases.append(("--no-runs, from twin_section3.toml", dataclasses.replace(measurements, run=()),
                  load_chassis(SECTION3)))
    results = []
    for label, measured, start in cases:
        result = calibrate(measured, preset("paper"), start)
        results.append(result)
        within = sum(row.within for row in result.rows)
        lines.append(table_row(label, f"{result.wall_s:.1f} s",
                               f"{result.fit.evaluations}/{MAX_EVALUATIONS}, {within}/{len(result.rows)}",
                               f"< {GOAL_S:g} s"))
    lines += target_rows(results[0])
    lines += table_head("open loop against Section III (measured)", "supply solved every step")
    for label, measured, new, old in open_loop_rows(measurements):
        change = f"{100 * (new - old) / abs(old):+.3f} %" if abs(old) > 1e-6 else f"{new - old:+.4f}"
        lines.append(table_row(f"  {label}", f"{new:.4f}", f"{old:.4f} ({change})", measured))
    publish("calibration", "\n".join(lines) + "\n\nDomain gap: the recorded runs' frames against the twin's "
            "closed loop (seed 0, paper)\n\n" + domain_gap())


if __name__ == "__main__":
    main()
