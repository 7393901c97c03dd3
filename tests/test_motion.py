"""controller/motion.py: the motion model of Eq. 5-8, on hand-worked numbers."""
import math

import numpy as np
import pytest

from controller.motion import control_rates, control_vector, moving, rates
from controller.params import MotionParams

MOTION = MotionParams(speed_full_mps=0.52, speed_decay=5.0, yaw_rate_full_dps=132.0, dead_band_duty=0.6)


def test_rates_eq5_eq6_by_hand():
    assert rates(0.52, 5.0, 132.0, 1.0, 1.0) == pytest.approx((-0.52, 0.0))
    assert rates(0.52, 5.0, 132.0, 0.0, 1.0) == pytest.approx((-0.26 * math.exp(-5), 132.0))
    assert rates(0.52, 5.0, 132.0, 1.0, 0.0) == pytest.approx((-0.26 * math.exp(-5), -132.0))


def test_the_dead_band_eq8_stops_both_rates_and_arrays_work_elementwise():
    left, right = np.array([0.59, 0.6, 0.0, 0.3]), np.array([0.59, 0.0, 0.6, 0.3])
    assert moving(left, right, 0.6).tolist() == [False, True, True, False]
    range_rate, angle_rate = control_rates(MOTION, left, right)
    assert range_rate.tolist()[0] == 0.0 and range_rate.tolist()[3] == 0.0
    assert range_rate[1] == pytest.approx(-0.5 * 0.52 * 0.6 * math.exp(-5 * 0.6))
    assert angle_rate.tolist() == pytest.approx([0.0, -132.0 * 0.6, 132.0 * 0.6, 0.0])


def test_control_vector_is_the_rates_times_dt_eq7():
    assert control_vector(0.1, 1.0, 1.0, MOTION) == pytest.approx([-0.052, 0, 0, 0])
    assert control_vector(0.1, 0.0, 1.0, MOTION) == pytest.approx([-0.026 * math.exp(-5), 13.2, 0, 0])
    assert not control_vector(0.1, 0.59, 0.59, MOTION).any()
