"""controller/tracker.py against a direct numpy transcription of Eq. 16-17 and hand-worked U (Eq. 5-8)."""
import math

import numpy as np
import pytest

from controller.motion import control_vector
from controller.params import MotionParams, TrackerParams
from controller.tracker import Tracker, transition, wrap_deg

MOTION = MotionParams()


def test_control_vector_eq5_to_eq8():
    # Both sides at 1 for 0.1 s: the car closes s_R dt = 0.052 m, no turn.
    assert control_vector(0.1, 1.0, 1.0, MOTION) == pytest.approx([-0.052, 0, 0, 0])
    # Right 1, left 0: the ball swings right at s_theta = 132 deg/s; forward speed decays by e^-5.
    assert control_vector(0.1, 0.0, 1.0, MOTION) == pytest.approx([-0.026 * math.exp(-5), 13.2, 0, 0])
    assert control_vector(0.1, 1.0, 0.0, MOTION)[1] == pytest.approx(-13.2)
    # Below the dead band nothing moves.
    assert not control_vector(0.1, 0.59, 0.59, MOTION).any()
    assert control_vector(0.1, 0.6, 0.0, MOTION)[0] < 0


def test_transition_eq3():
    a = transition(0.25)
    assert np.array_equal(a, [[1, 0, 0.25, 0], [0, 1, 0, 0.25], [0, 0, 1, 0], [0, 0, 0, 1]])


def _direct(x, p, dt, u, z, r, q):
    """Eq. 16-17 written out with numpy, independent of filterpy."""
    a = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    h = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], float)
    x = a @ x + u
    p = a @ p @ a.T + q
    if z is not None:
        k = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
        x = x + k @ (z - h @ x)
        p = p - k @ h @ p
    return x, p


@pytest.mark.parametrize("apply_control", [True, False])
def test_filter_matches_direct_transcription(apply_control):
    rng = np.random.default_rng(2019)
    params = TrackerParams(apply_control=apply_control, p0_diag=(0.01, 1.0, 0.0, 0.0))
    tracker = Tracker(params, MOTION)
    x = np.array(params.x0, float)
    p = np.diag(params.p0_diag)
    q = np.diag(params.q_diag)
    for _ in range(300):
        dt = float(rng.uniform(0.0, 0.2))
        left, right = (float(v) for v in rng.uniform(0, 1, 2))
        visible = rng.random() < 0.7
        z = np.array([rng.uniform(0.3, 2.0), rng.uniform(-30, 20)]) if visible else None
        sigma = 0.2 * z[0] if visible else 0.0
        u = control_vector(dt, left, right, MOTION) if apply_control else np.zeros(4)
        x, p = _direct(x, p, dt, u, z, np.diag([sigma, 0.5]), q)
        tracker.predict(dt, left, right)
        if visible:
            tracker.update(z[0], z[1], sigma)
        np.testing.assert_allclose(tracker.state, x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(tracker.covariance, p, rtol=1e-7, atol=1e-12)
        cov = tracker.covariance
        assert np.array_equal(cov, cov.T)
        assert np.linalg.eigvalsh(cov).min() >= -1e-12


def test_first_update_from_zero_covariance_worked_by_hand():
    # P_0 = 0, dt = 0: P = Q, K_r = 3e-4 / (3e-4 + sigma_r), K_theta = 0.1 / (0.1 + 0.5).
    t = Tracker(TrackerParams(), MOTION)
    t.predict(0.0, 0.0, 0.0)
    t.update(0.776, 3.46, 0.0796)
    assert t.range_m == pytest.approx(1 + 3e-4 / (3e-4 + 0.0796) * (0.776 - 1))
    assert t.angle_deg == pytest.approx(3.46 / 6)
    assert t.sigma_angle_deg == pytest.approx(math.sqrt(0.1 - 0.1 * 0.1 / 0.6))


def test_coasting_grows_the_covariance_and_moves_at_the_rates():
    t = Tracker(TrackerParams(x0=(1.0, 0.0, -0.1, 5.0)), MOTION)
    for _ in range(10):
        t.predict(0.1, 0.0, 0.0)
    assert t.range_m == pytest.approx(0.9) and t.angle_deg == pytest.approx(5.0)
    assert t.sigma_range_m > math.sqrt(10 * 3e-4)


def test_the_angle_estimate_is_wrapped_to_one_turn():
    # 100 deg/s for 10 s: 1000 deg = 2 turns + 280 deg, i.e. -80 deg.
    t = Tracker(TrackerParams(x0=(1.0, 0.0, 0.0, 100.0)), MOTION)
    for _ in range(100):
        t.predict(0.1, 0.0, 0.0)
        assert -180.0 < t.angle_deg <= 180.0
    assert t.angle_deg == pytest.approx(-80.0)
    assert wrap_deg(180.0) == 180.0 and wrap_deg(-180.0) == 180.0 and wrap_deg(-190.0) == 170.0


def test_the_angle_innovation_goes_the_short_way_round():
    # Estimate 179 deg, measurement -179 deg: 2 deg apart across +-180, not 358 deg the long way.
    t = Tracker(TrackerParams(x0=(1.0, 179.0, 0.0, 0.0)), MOTION)
    t.predict(0.0, 0.0, 0.0)
    t.update(1.0, -179.0, 0.2)
    gain = 0.1 / (0.1 + 0.5)  # P = Q = 0.1 deg^2, R = 0.5 deg
    assert t.angle_deg == pytest.approx(wrap_deg(179.0 + 2.0 * gain))
