"""controller/steering.py: Eq. 21 at hand-worked points."""
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.params import SteeringParams, preset
from controller.steering import steer

PAPER = preset("paper").steering
FLOWN = preset("flown2019").steering


@pytest.mark.parametrize("range_m,angle_deg,left,right", [
    (0.45, 0.0, 0.0, 0.0),                                   # at r_d, dead ahead: d_t = 0
    (0.95, 0.0, 1.0, math.cos(math.radians(15))),            # phi = theta_0 = 15 > 0: right is inner
    (0.60, -5.0, 0.55 * math.cos(math.radians(45)), 0.55),  # phi = -45, d_t = 0.45 + 0.1
    (0.80, 10.0, 1.0, 0.0),                                  # phi = 135 -> 90: cos 90 = 0
    (0.50, -1.25, 0.175, 0.175),                             # phi = 0 (<= 0 branch), d_t = 0.15 + 0.025
    (0.30, 0.0, 0.0, 0.0),                                   # closer than r_d: d_t clipped to 0, no reverse
])
def test_paper_law(range_m, angle_deg, left, right):
    d = steer(range_m, angle_deg, PAPER)
    assert (d.duty_left, d.duty_right) == (pytest.approx(left, abs=1e-12), pytest.approx(right, abs=1e-12))


def test_flown_clips_before_the_offset_and_cuts_the_inner_wheel():
    # leftTurnKalman frame 17 logged (0.258819045103, 1.0) for the filter's (0.708 m, -13.59 deg):
    # 7 x -13.59 = -95 -> -90, + 15 = -75, cos 75 = 0.2588 (Eq. 21 as printed would give cos 80.1).
    d = steer(0.708, -13.59, FLOWN)
    assert (d.duty_left, d.duty_right) == (pytest.approx(0.258819045103), 1.0)
    assert d.command_angle_deg == -75.0
    # 7 x 12 + 15 = 99 -> 90 > 80: the right (inner) wheels stop.
    assert steer(1.0, 12.0, FLOWN)[:2] == (1.0, 0.0)
    # 7 x 9 + 15 = 78 <= 80: they do not.
    assert steer(1.0, 9.0, FLOWN).duty_right == pytest.approx(math.cos(math.radians(78)))
    # Throttle: 3 (r - 0.30) + 0.08 |theta|.
    assert steer(0.35, -2.0, FLOWN).throttle_duty == pytest.approx(0.15 + 0.16)


def test_non_finite_inputs_stop():
    assert steer(float("nan"), 0.0, PAPER)[:2] == (0.0, 0.0)
    assert steer(1.0, float("inf"), PAPER)[:2] == (0.0, 0.0)


@given(r=st.floats(-10, 10), a=st.floats(-180, 180), gain=st.floats(-50, 50), theta0=st.floats(-90, 90),
       cutoff=st.one_of(st.none(), st.floats(0, 90)), clip_first=st.booleans(), scale=st.floats(0, 1))
def test_duties_always_in_unit_interval(r, a, gain, theta0, cutoff, clip_first, scale):
    p = SteeringParams(steer_gain=gain, theta0_deg=theta0, inner_cutoff_deg=cutoff,
                       clip_steer_before_offset=clip_first, inner_scale=scale)
    d = steer(r, a, p)
    assert 0.0 <= d.duty_left <= 1.0 and 0.0 <= d.duty_right <= 1.0
    assert max(d.duty_left, d.duty_right) == pytest.approx(d.throttle_duty)


def _unchecked(**changes):
    """Steering constants that skipped validation (a stand-in with the same attributes)."""
    import dataclasses
    import types
    return types.SimpleNamespace(**{**dataclasses.asdict(PAPER), **changes})


@pytest.mark.parametrize("changes,range_m,angle_deg", [
    ({"angle_throttle_gain_per_deg": math.inf}, 1.0, 0.0),   # inf x 0 = NaN throttle
    ({"throttle_gain_per_m": math.nan}, 1.0, 5.0),
    ({"steer_gain": math.inf}, 1.0, 0.0),                    # inf x 0 = NaN command angle
    ({"inner_scale": math.nan}, 1.0, 5.0),
])
def test_nan_anywhere_in_the_law_gives_a_stop_never_full_throttle(changes, range_m, angle_deg):
    d = steer(range_m, angle_deg, _unchecked(**changes))
    assert (d.duty_left, d.duty_right, d.throttle_duty) == (0.0, 0.0, 0.0)
    assert d.stop_reason == "not_finite"


def test_a_finite_law_has_no_stop_reason():
    assert steer(0.8, 3.0, PAPER).stop_reason == ""
    assert steer(float("nan"), 0.0, PAPER).stop_reason == "not_finite"
