"""calibration/fit/consistency.py: the bounds the report's own numbers set, by hand and on the twin."""
import dataclasses
import math

import pytest

from calibration.fit.consistency import (
    speed_decay_ceiling,
    speed_decay_conflict,
    yellow_area_at_1m_pct,
    yellow_area_conflict,
)
from calibration.fit.measurements import Straight, load_measurements
from calibration.fit.section3_runs import TwinFloor
from twin.sim.chassis_params import model_chassis

REPORT = load_measurements()


def eq5_speed_mps(s_r: float, s_d: float, duty_left: float, duty_right: float) -> float:
    """Eq. 5's forward speed, written out again here."""
    return 0.5 * s_r * (duty_left + duty_right) * math.exp(-s_d * abs(duty_right - duty_left))


def test_the_report_caps_s_d_at_0_735():
    # ln(0.52 x 1.6 / (2 x 0.31)) / 0.4 = ln(1.34194) / 0.4
    assert speed_decay_ceiling(REPORT) == pytest.approx(0.7353, abs=1e-4)
    # at the ceiling, Eq. 5 drives (1, 0.6) exactly as fast as both sides at 0.6 do: 0.31 m/s
    assert eq5_speed_mps(0.52, speed_decay_ceiling(REPORT), 0.6, 1.0) == pytest.approx(0.31)
    # the report's s_d = 5 has the car slower than its slow side alone: 0.056 m/s against 0.31
    assert eq5_speed_mps(0.52, 5.0, 0.6, 1.0) == pytest.approx(0.0563, abs=1e-4)
    assert "cap s_d at 0.735" in speed_decay_conflict(REPORT)


def test_an_s_d_below_the_ceiling_is_no_conflict():
    modest = dataclasses.replace(REPORT, speed_decay=dataclasses.replace(REPORT.speed_decay, s_d=0.5))
    assert speed_decay_conflict(modest) == ""
    only_full = dataclasses.replace(REPORT, straight=(Straight(1.0, 0.52, 0.01), Straight(0.5, 0.0, 0.005)))
    assert speed_decay_ceiling(only_full) is None and speed_decay_conflict(only_full) == ""


def test_the_yellow_ball_at_1m_contradicts_the_range_constant():
    assert yellow_area_at_1m_pct(REPORT) == pytest.approx(0.3481)  # 0.59^2
    assert "puts it at 0.348 %" in yellow_area_conflict(REPORT)
    agreeing = dataclasses.replace(REPORT, ball=dataclasses.replace(REPORT.ball, yellow_area_pct_at_1m=0.36))
    assert yellow_area_conflict(agreeing) == ""


@pytest.mark.parametrize("inner_duty", [0.6, 0.8])
def test_the_twin_turns_no_slower_than_its_inner_side_drives(inner_duty):
    """The physical fact behind the ceiling, on the twin: v(1, d) >= v(d, d), both ways round."""
    floor = TwinFloor(model_chassis())
    alone = floor.drive(inner_duty, inner_duty).speed_mps
    assert alone > 0.25
    for left, right in ((inner_duty, 1.0), (1.0, inner_duty)):
        turning = floor.drive(left, right)
        assert abs(turning.yaw_rate_dps) > 2.0  # a real turn (straight, the toe's drift: 0.7 deg/s)
        assert turning.speed_mps >= 0.99 * alone  # 1 %: the battery sags more with the outer side loaded
