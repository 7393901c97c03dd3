"""calibration/fit/camera_fit.py and motion_fit.py recover known constants."""
import dataclasses
import math

import numpy as np
import pytest

from calibration.fit.camera_fit import BallSighting, fit_camera, fit_camera_folder
from calibration.fit.motion_fit import fit_motion, motion_rows
from controller.motion import control_vector, rates
from controller.params import MotionParams, TrackerParams, preset
from controller.tracker import Tracker


def test_camera_fit_recovers_eq13_and_eq14_from_exact_sightings():
    rng = np.random.default_rng(1)
    alpha_x, beta0, c = 0.51, -27.5, 0.61
    sightings = []
    for _ in range(20):
        x_pct = rng.uniform(5, 95)
        area = rng.uniform(0.1, 3.0)
        sightings.append(BallSighting("f", c / math.sqrt(area), alpha_x * x_pct + beta0, x_pct, area))
    got = fit_camera(sightings)
    assert got[:3] == pytest.approx((alpha_x, beta0, c), rel=1e-9)
    assert got[3] < 1e-9 and got[4] < 1e-9


def test_the_range_constant_weighs_each_sightings_relative_error_alike():
    # r sqrt(A) of 0.5 at 0.3 m and 0.72 at 1.5 m: Eq. 14 in logs gives their geometric mean, 0.6;
    # least squares in metres would give 0.703, almost the far one's alone.
    near = BallSighting("near", 0.3, 0.0, 20.0, (0.5 / 0.3) ** 2)
    far = BallSighting("far", 1.5, 10.0, 60.0, (0.72 / 1.5) ** 2)
    assert fit_camera([near, far])[2] == pytest.approx(0.6, rel=1e-12)


def test_camera_fit_needs_two_columns():
    s = BallSighting("f", 1.0, 0.0, 50.0, 0.5)
    with pytest.raises(ValueError, match="two or more"):
        fit_camera([s, s])


def test_camera_fit_from_a_folder_of_drawn_balls(tmp_path):
    """Disks drawn where Eq. 13-14 with the paper constants put them, read back from PNGs."""
    cv2 = pytest.importorskip("cv2")
    p = dataclasses.replace(preset("paper").perception, position="centroid")
    lines = ["file,range_m,angle_deg"]
    for i, x_px in enumerate([12, 25, 40, 52, 66]):
        frame = np.full((240, 320, 3), 70, np.uint8)
        radius = 6 + i
        cv2.circle(frame, (x_px * 4, 120), radius, (0, 255, 255), -1)  # BGR yellow
        area_pct = 100 * np.count_nonzero(frame[..., 0] == 0) / (240 * 320)
        angle = p.alpha_x_deg_per_pct * 100 * (x_px * 4) / 320 + p.beta0_deg
        cv2.imwrite(str(tmp_path / f"{i}.png"), frame)
        lines.append(f"{i}.png,{p.range_const_m / math.sqrt(area_pct)},{angle}")
    (tmp_path / "labels.csv").write_text("\n".join(lines) + "\n")
    fit = fit_camera_folder(tmp_path, p)
    assert fit.used == 5 and fit.skipped == ()
    assert fit.alpha_x_deg_per_pct == pytest.approx(0.495, abs=1e-6)
    assert fit.beta0_deg == pytest.approx(-29.2, abs=1e-4)
    assert fit.range_const_m == pytest.approx(0.59, rel=1e-6)


def test_motion_fit_recovers_known_constants_from_a_log():
    rng = np.random.default_rng(5)
    n = 400
    left = rng.uniform(0, 1, n)
    right = rng.uniform(0, 1, n)
    truth = np.array([0.48, 4.2, 140.0])
    rr, ar = rates(*truth, left, right)
    moving = np.maximum(left, right) >= 0.6
    cols = {
        "duty_left": left, "duty_right": right, "visible": np.ones(n + 1, bool)[:n],
        # the rates after frame i follow the duties of frame i - 1
        "kf_range_rate": np.concatenate([[0], np.where(moving, rr, 0)[:-1]]) + rng.normal(0, 0.005, n),
        "kf_angle_rate": np.concatenate([[0], np.where(moving, ar, 0)[:-1]]) + rng.normal(0, 0.5, n),
    }
    fit = fit_motion(motion_rows(cols))
    assert fit.rows == moving[:-1].sum()
    assert (fit.speed_full_mps, fit.speed_decay, fit.yaw_rate_full_dps) == (
        pytest.approx(0.48, rel=0.03), pytest.approx(4.2, rel=0.1), pytest.approx(140.0, rel=0.01))
    assert all(0 < s < 1 for s in fit.sigma[:2])


def test_motion_fit_refuses_too_few_rows():
    with pytest.raises(ValueError, match="at least 3"):
        fit_motion(np.zeros((2, 4)))


def _tracked_log(truth: MotionParams, filter_motion: MotionParams, apply_control: bool, seed: int) -> dict:
    """A still ball approached at one random pair of duties, tracked by the real filter (telemetry columns).

    The car's true motion is Eq. 5-6 with ``truth``; the filter predicts with ``filter_motion``.
    """
    rng = np.random.default_rng(seed)
    dt, range_m, angle_deg = 0.1, 4.0, 0.0
    tracker = Tracker(TrackerParams(apply_control=apply_control, x0=(range_m, 0.0, 0.0, 0.0)), filter_motion)
    left, right = rng.uniform(0.6, 1.0, 2)
    cols = {k: [] for k in ("duty_left", "duty_right", "visible", "kf_range_rate", "kf_angle_rate")}
    for frame in range(80):
        if frame:  # the duties of the last frame moved the car until this one
            u = control_vector(dt, left, right, truth)
            range_m, angle_deg = range_m + u[0], angle_deg + u[1]
            tracker.predict(dt, left, right)
        tracker.update(range_m + rng.normal(0, 0.005), angle_deg + rng.normal(0, 0.2), 0.02)
        for key, value in zip(cols, (left, right, True, tracker.kf.x[2], tracker.kf.x[3])):
            cols[key].append(value)
    return {k: np.array(v) for k, v in cols.items()}


SETTLED = 50
"""Frames after which the filter's rates have converged at fixed duties."""


@pytest.mark.parametrize("apply_control", [False, True])
def test_motion_fit_through_the_real_filter(apply_control):
    """Round trip: the fit recovers the true constants from the filter's logged rates, whether the
    filter applied a (wrong) motion model or none; without adding it back the fit is far off."""
    truth = MotionParams(speed_full_mps=0.45, speed_decay=0.5, yaw_rate_full_dps=120.0, dead_band_duty=0.6)
    wrong = MotionParams(speed_full_mps=0.30, speed_decay=2.0, yaw_rate_full_dps=90.0, dead_band_duty=0.6)
    logs = [_tracked_log(truth, wrong, apply_control, seed) for seed in range(12)]
    applied = wrong if apply_control else None
    fit = fit_motion(np.concatenate([motion_rows(c, 0.6, applied)[SETTLED:] for c in logs]))
    assert fit.speed_full_mps == pytest.approx(0.45, rel=0.05)
    assert fit.speed_decay == pytest.approx(0.5, abs=0.25)
    assert fit.yaw_rate_full_dps == pytest.approx(120.0, rel=0.05)
    if apply_control:
        naive = fit_motion(np.concatenate([motion_rows(c, 0.6)[SETTLED:] for c in logs]))
        assert naive.yaw_rate_full_dps < 60.0  # only the model's error: 120 - 90 deg/s
