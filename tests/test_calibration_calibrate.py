"""calibration/fit/calibrate.py and table.py: the Section III calibration meets every target the measurements allow;
with the recorded runs the fit meets the runs and the spins from rest pull apart (a measured conflict)."""
import dataclasses
import json
from pathlib import Path

import pytest

import calibration as calibration_package
from calibration.fit.calibrate import MAX_EVALUATIONS, calibrate, write_params_file, write_report
from calibration.fit.measurements import load_measurements
from calibration.fit.target_table import Row, format_table
from controller.params import load_params, preset
from twin.sim.chassis_params import load_chassis, model_chassis

RULED_OUT = {
    "s_d, Eq. 5 (fitted to the twin's unequal-duty runs)": "cap s_d at 0.735",
    "yellow ball at 1 m": "puts it at 0.348 %",
}
"""Rows the report's own numbers rule out (calibration/fit/consistency.py), with what their note says."""


SECTION3 = Path(calibration_package.__file__).parent / "fit" / "twin_section3.toml"


@pytest.fixture(scope="module")
def calibration():
    """Section III alone (`twin calibrate --no-runs`) from its own fit, calibration/fit/twin_section3.toml."""
    return calibrate(dataclasses.replace(load_measurements(), run=()), preset("paper"), load_chassis(SECTION3))


@pytest.fixture(scope="module")
def with_runs():
    """The default measurements (Section III and the two 2019 runs) from the model, which is their fit."""
    return calibrate(load_measurements(), preset("paper"), model_chassis())


def test_with_the_runs_the_fit_meets_them_and_the_spins_from_rest_are_the_measured_conflict(with_runs):
    """The runs' judged duty bins (the pivot at 0.26 / 1.0, standing still, straight) within 15 %; the spins from
    rest 8-12 % slow (115.6 / -124.2 deg/s against 130 / -134 on 2026-12-15), the fit's grip near the model's."""
    assert with_runs.fit.evaluations <= MAX_EVALUATIONS // 2
    assert with_runs.physics.tyre_friction == pytest.approx(model_chassis().tyre_friction, rel=0.05)
    assert set(with_runs.fit.sigma) == set(with_runs.fit.interval_95) and "tyre_friction" in with_runs.fit.sigma
    judged = {name: [b for b in bins if b["judged"]] for name, bins in with_runs.run_bins.items()}
    assert {name: len(bins) for name, bins in judged.items()} == {"leftTurnKalman": 1, "sporadicObscurationNoKalman": 2}
    assert all(b["within_true"] for bins in judged.values() for b in bins)
    pivot = judged["leftTurnKalman"][0]
    assert pivot["duty_left_median"] == pytest.approx(0.26, abs=0.005) and pivot["real_median_dps"] > 45.0
    rows = {row.measurement: row for row in with_runs.rows}
    for name, low, high in (("spin, left 0 / right 1 (CCW +)", -14.0, -8.0),
                            ("spin, left 1 / right 0 (CCW +)", 5.0, 10.0)):
        assert low < rows[name].error < high and not rows[name].within, name
    assert rows["speed at duty 0.55, from rest"].within and rows["theta_0 that drives straight, Eq. 21"].within


def test_the_default_fit_converges_well_inside_its_budget(calibration):
    # The wall time (goal: under 60 s) is in `make bench`; here the deterministic part of it.
    assert calibration.fit.evaluations <= MAX_EVALUATIONS // 2


def test_the_table_meets_every_target_the_measurements_allow(calibration):
    rows = {row.measurement: row for row in calibration.rows}
    missed = {name for name, row in rows.items() if not row.within}
    assert missed == set(RULED_OUT), format_table(calibration.rows)
    for name, note in RULED_OUT.items():
        assert note in rows[name].conflict
    assert all(not row.conflict for name, row in rows.items() if name not in RULED_OUT)
    assert rows["speed at duty 0.55, from rest"].twin < 0.005
    assert rows["s_d, Eq. 5 (fitted to the twin's unequal-duty runs)"].twin < 0.735  # below Newton's ceiling


def test_the_controller_gets_the_twins_constants(calibration):
    motion, steering = calibration.params.motion, calibration.params.steering
    rows = {row.measurement: row for row in calibration.rows}
    assert motion.speed_full_mps == pytest.approx(rows["speed at duty 1"].twin, rel=0.01)
    assert motion.yaw_rate_full_dps == pytest.approx(131.0, abs=4.0)  # Eq. 6's s_theta, the report's 132
    assert 0.55 < motion.dead_band_duty < 0.6  # Eq. 8
    assert steering.theta0_deg == rows["theta_0 that drives straight, Eq. 21"].twin
    assert calibration.params.perception.range_const_m == rows["range constant, Eq. 14 (yellow)"].twin


def test_the_params_file_loads_unchanged_for_the_controller_and_the_twin(calibration, tmp_path):
    path = write_params_file(tmp_path / "params.toml", calibration.params, calibration.physics, "a test")
    assert path.read_text().startswith("# a test\n")
    assert load_params(path) == calibration.params
    assert load_chassis(path) == calibration.physics
    report = json.loads(write_report(tmp_path / "calib.json", calibration).read_text())
    assert [r["measurement"] for r in report["table"]] == [r.measurement for r in calibration.rows]
    assert report["twin"]["motor_constant_left_v_s_per_rad"] == calibration.physics.motor_constant_left_v_s_per_rad
    assert set(report["fit"]["sigma"]) == {"motor_constant_left_v_s_per_rad", "motor_constant_right_v_s_per_rad",
                                           "gear_coulomb_friction_nm", "front_axle_toe_deg"}


@pytest.mark.parametrize("row,within,error", [
    (Row("speed", "m/s", 0.5, 0.509, 0.02, True), True, 1.8),
    (Row("speed", "m/s", 0.5, 0.52, 0.02, True), False, 4.0),
    (Row("spin", "deg/s", -134.0, -130.0, 0.03, True), True, 100 * 4 / 134),
    (Row("theta_0", "deg", 15.0, 9.0, 5.0, False), False, -6.0),
    (Row("still", "m/s", 0.0, float("nan"), 0.005, False), False, None),
])
def test_rows_judge_their_error(row, within, error):
    assert row.within is within
    if error is None:
        assert row.to_dict()["error"] is None and "n/a" in format_table([row])
    else:
        assert row.error == pytest.approx(error)
