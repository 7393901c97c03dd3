"""controller/car/drive.py: the L293D pins follow the duties; nothing out of [0, 1] reaches them."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.car.config import CarParams
from controller.car.drive import DutyOutOfRange
from tests.car_support import Board

LEFT = dict(pwm=12, forward=6, backward=22)
RIGHT = dict(pwm=13, forward=23, backward=24)


@pytest.fixture
def board():
    b = Board(with_panel=False)
    yield b
    b.close()


def side_state(board, side):
    return (board.pin(side["pwm"]).state, board.pin(side["forward"]).state, board.pin(side["backward"]).state)


def test_motors_are_off_from_construction_with_100_hz_pwm_on_the_enable_pins(board):
    for side in (LEFT, RIGHT):
        assert side_state(board, side) == (0.0, False, False)
        assert board.pin(side["pwm"]).frequency == 100
        assert board.pin(side["pwm"]).function == "output"
        assert board.pin(side["forward"]).function == board.pin(side["backward"]).function == "output"
        assert board.pin(side["pwm"]).changes == []  # never driven, not even for an instant


def test_duties_go_to_the_enable_pins_and_forward_to_the_inputs(board):
    board.drive.set_duties(0.7, 0.3)
    assert side_state(board, LEFT) == (0.7, True, False)
    assert side_state(board, RIGHT) == (0.3, True, False)
    assert board.drive.duties == (0.7, 0.3)
    board.drive.set_duties(0.0, 1.0)
    assert side_state(board, LEFT) == (0.0, False, False)  # duty 0: enable low, both inputs low (coast)
    assert side_state(board, RIGHT) == (1.0, True, False)
    board.drive.stop()
    assert side_state(board, LEFT) == side_state(board, RIGHT) == (0.0, False, False)


@pytest.mark.parametrize("bad", [math.nan, -0.01, 1.0001, math.inf, -math.inf, "0.5", None, True])
@pytest.mark.parametrize("side", ["left", "right"])
def test_a_bad_duty_stops_both_motors_and_raises(board, bad, side):
    board.drive.set_duties(0.6, 0.8)
    duties = (bad, 0.5) if side == "left" else (0.5, bad)
    with pytest.raises(DutyOutOfRange, match=f"duty_{side}=.*outside \\[0, 1\\].*both motors stopped"):
        board.drive.set_duties(*duties)
    assert side_state(board, LEFT) == side_state(board, RIGHT) == (0.0, False, False)


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True))
def test_any_pair_of_floats_is_either_driven_exactly_or_stops_both(duty_left, duty_right):
    board = Board(with_panel=False)
    try:
        board.drive.set_duties(0.5, 0.5)
        valid = all(0.0 <= d <= 1.0 for d in (duty_left, duty_right))
        if valid:
            board.drive.set_duties(duty_left, duty_right)
            assert board.pwm() == (duty_left, duty_right)
        else:
            with pytest.raises(DutyOutOfRange):
                board.drive.set_duties(duty_left, duty_right)
            assert board.pwm() == (0.0, 0.0)
        for bcm in (12, 13):
            assert all(0.0 <= v <= 1.0 for _, v in board.pin(bcm).changes)
    finally:
        board.close()


def test_pins_come_from_the_car_params():
    car = CarParams(left_pwm_pin=18, right_pwm_pin=19, left_forward_pin=2, left_backward_pin=3,
                    right_forward_pin=7, right_backward_pin=8, pwm_frequency_hz=250.0,
                    left_turn_led_pin=10, right_turn_led_pin=11, error_led_pin=17, ready_led_pin=20,
                    active_led_pin=25, start_stop_button_pin=27, shutdown_button_pin=15)
    board = Board(car, with_panel=False)
    try:
        board.drive.set_duties(0.25, 0.75)
        assert (board.pin(18).state, board.pin(2).state, board.pin(3).state) == (0.25, True, False)
        assert (board.pin(19).state, board.pin(7).state, board.pin(8).state) == (0.75, True, False)
        assert board.pin(18).frequency == 250.0
        assert board.pin(12).state == board.pin(13).state == 0  # the default pins are untouched
    finally:
        board.close()


def test_close_leaves_the_motors_off(board):
    board.drive.set_duties(0.9, 0.9)
    board.drive.close()
    assert board.pwm() == (0.0, 0.0)
    assert board.pin(6).state == board.pin(23).state == 0
