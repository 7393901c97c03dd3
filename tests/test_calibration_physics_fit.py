"""calibration/fit/physics_fit.py: the least-squares fit recovers a twin's parameters from its own runs."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import calibration
from calibration.fit.measurements import Run, Straight, StraightCorrection, load_measurements
from calibration.fit.physics_fit import FITTED, fit_physics, observe, start_duty_of, with_dead_band
from calibration.fit.run_fit import load_series, series_bins, window_confidence
from calibration.fit.section3_runs import TwinFloor, straight_theta0_deg
from controller.params import preset
from twin.sim.chassis_params import load_chassis, model_chassis

STEERING = preset("paper").steering
REPORT = dataclasses.replace(load_measurements(), run=())  # Section III alone
SECTION3 = load_chassis(Path(calibration.__file__).parent / "fit" / "twin_section3.toml")
"""The Section-III-only fit, the model these tests of the Section III fit were worked out on."""


def test_the_dead_band_sits_between_the_still_and_the_moving_runs():
    assert start_duty_of(REPORT) == pytest.approx(0.575)
    floor = TwinFloor(with_dead_band(model_chassis(), start_duty_of(REPORT)))
    assert floor.drive(0.55, 0.55).speed_mps < 0.002
    assert floor.drive(0.6, 0.6).speed_mps > 0.25


def test_the_dead_band_without_a_moving_run_above_it():
    coarse = dataclasses.replace(REPORT, straight=(Straight(1.0, 0.5, 0.01), Straight(0.5, 0.0, 0.005)))
    assert start_duty_of(coarse) == pytest.approx(0.75)  # half way to the next moving run
    still_on_top = dataclasses.replace(REPORT, straight=(Straight(0.4, 0.1, 0.01), Straight(0.5, 0.0, 0.005)))
    assert start_duty_of(still_on_top) == pytest.approx(0.525)
    moving_only = dataclasses.replace(REPORT, straight=(Straight(1.0, 0.5, 0.01),))
    assert start_duty_of(moving_only) is None
    assert with_dead_band(model_chassis(), None) == model_chassis()


@pytest.fixture(scope="module")
def synthetic():
    """A different car (stronger left, weaker right, stiffer gearboxes, less toe), 'measured' on the
    twin with a lab's instruments: sigmas a quarter of the report's, so that the sides separate."""
    base = SECTION3
    truth = with_dead_band(dataclasses.replace(
        base,
        motor_constant_left_v_s_per_rad=1.04 * base.motor_constant_left_v_s_per_rad,
        motor_constant_right_v_s_per_rad=0.97 * base.motor_constant_right_v_s_per_rad,
        gear_coulomb_friction_nm=1.5 * base.gear_coulomb_friction_nm,
        front_axle_toe_deg=base.front_axle_toe_deg - 0.3), start_duty_of(REPORT))
    seen = observe(truth, REPORT, STEERING)
    theta0 = straight_theta0_deg(TwinFloor(truth), STEERING, (10.0, 20.0))
    measured = dataclasses.replace(
        REPORT,
        straight=tuple(dataclasses.replace(s, speed_mps=o.speed_mps if s.speed_mps > 0 else 0.0,
                                           sigma_mps=s.sigma_mps / 4)
                       for s, o in zip(REPORT.straight, seen.straight)),
        spin=tuple(dataclasses.replace(s, yaw_rate_dps=o.yaw_rate_dps, sigma_dps=1.0)
                   for s, o in zip(REPORT.spin, seen.spin)),
        straight_correction=StraightCorrection(theta0, 5.0))
    return truth, measured, fit_physics(measured, base, STEERING)


def test_fit_recovers_known_parameters_from_synthetic_twin_data(synthetic):
    truth, _, fit = synthetic
    for name in FITTED:
        assert abs(getattr(fit.physics, name) - getattr(truth, name)) <= 2.0 * fit.sigma[name], name
    for name in ("motor_constant_left_v_s_per_rad", "motor_constant_right_v_s_per_rad"):
        assert fit.sigma[name] < 0.05 * getattr(truth, name)  # the sides are well measured
        assert getattr(fit.physics, name) == pytest.approx(getattr(truth, name), rel=0.03)
    assert fit.physics.front_axle_toe_deg == pytest.approx(truth.front_axle_toe_deg, abs=0.15)
    assert fit.physics.tyre_friction == SECTION3.tyre_friction  # not fitted without runs: see the module's notes


def test_the_fitted_twin_reproduces_the_synthetic_measurements(synthetic):
    _, measured, fit = synthetic
    o = fit.observation
    # Within one of these lab sigmas (a quarter of the report's: 0.8 % of the speed): in the flat valley
    # between the motor constants and the gearbox friction the forward-difference trust region stops
    # about 0.7 sigma short of the truth (central differences get to 0.24 sigma for three times the runs).
    for s, seen in zip(measured.straight, o.straight):
        assert seen.speed_mps == pytest.approx(s.speed_mps, abs=s.sigma_mps)
    for s, seen in zip(measured.spin, o.spin):
        assert seen.yaw_rate_dps == pytest.approx(s.yaw_rate_dps, abs=0.5 * s.sigma_dps)
    assert o.theta0_deg == pytest.approx(measured.straight_correction.theta0_deg, abs=1.5)
    assert fit.cost < 0.5 and fit.evaluations <= 100  # the budget: about 0.3 s each


def test_window_confidence_is_the_mean_ncc_of_the_windows_pairs():
    ncc = np.array([np.nan, 0.9, 0.7, -0.2, np.nan])
    first, last = np.array([-1, 0, 0, 1, 2]), np.array([-1, 2, 2, 3, 4])
    # frame 1: pairs 1, 2 -> (0.9 + 0.7) / 2; frame 3: pairs 2, 3 -> (0.7 + 0) / 2; frame 4: pairs 3, 4 -> 0
    assert window_confidence(ncc, first, last) == pytest.approx([0.0, 0.8, 0.8, 0.35, 0.0])


@pytest.fixture(scope="module")
def synthetic_grip(real_runs):
    """A car with grip 0.6 'recorded' on the twin: leftTurnKalman's duties and frame windows, its yaw rates the
    twin's own, and Section III measured on it; the fit of the grip alone starts from the model's 0.84."""
    truth = dataclasses.replace(model_chassis(), tyre_friction=0.6)
    run = load_series(Run(real_runs / "leftTurnKalman", 20.0))
    seen = observe(truth, REPORT, STEERING, [run])
    recorded = dataclasses.replace(run, real_rate_dps=np.where(run.used, seen.runs[0], np.nan))
    measured = dataclasses.replace(
        REPORT, straight=tuple(dataclasses.replace(s, speed_mps=o.speed_mps if s.speed_mps > 0 else 0.0)
                               for s, o in zip(REPORT.straight, seen.straight)),
        spin=tuple(dataclasses.replace(s, yaw_rate_dps=o.yaw_rate_dps) for s, o in zip(REPORT.spin, seen.spin)))
    fit = fit_physics(measured, model_chassis(), STEERING, fitted=("tyre_friction",), series=[recorded],
                      max_evaluations=30)
    return truth, recorded, fit


def test_a_runs_yaw_rate_series_finds_the_grip_section3_cannot(synthetic_grip):
    truth, recorded, fit = synthetic_grip
    assert fit.series == (recorded,) and len(fit.observation.runs) == 1
    assert fit.physics.tyre_friction == pytest.approx(truth.tyre_friction, abs=0.03)
    assert abs(fit.physics.tyre_friction - truth.tyre_friction) <= 2.0 * fit.sigma["tyre_friction"] + 0.01
    assert 0 < fit.interval_95["tyre_friction"] < 0.2
    pivot = [b for b in series_bins(recorded, fit.observation.runs[0]) if b["judged"]]
    assert [round(b["duty_left_median"], 2) for b in pivot] == [0.26]
    assert pivot[0]["within_true"] and pivot[0]["true_over_real"] == pytest.approx(1.0, abs=0.05)
