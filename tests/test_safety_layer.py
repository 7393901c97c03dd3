"""controller/safety_layer.py: clipping, NaN and exceptions as safe stops, the coast limit, the columns."""
import logging
import math

import numpy as np
import pytest

from controller.follower import Follower
from controller.interface import Command, Controller
from controller.params import preset
from controller.perception import detect
from controller.safety_layer import STOP_CONTROLLER_ERROR, SafeController
from controller.steering import STOP_COAST_LIMIT, STOP_NOT_FINITE
from controller.telemetry import COLUMNS

PARAMS = preset("paper")
BLANK = np.full((60, 80, 3), 50, np.uint8)


def _ball(x0: int = 50) -> np.ndarray:
    frame = BLANK.copy()
    frame[28:32, x0:x0 + 4] = (255, 255, 0)
    return frame


class Fixed:
    """Replies with whatever it was given, and counts its calls."""

    def __init__(self, reply):
        self.reply, self.calls, self.resets = reply, 0, 0

    def reset(self):
        self.resets += 1

    def step(self, frame, t_s):
        self.calls += 1
        return self.reply(frame, t_s) if callable(self.reply) else self.reply


def _layer(controller, **kw):
    lines = []
    return SafeController(controller, PARAMS, name="test", on_fault=lines.append, **kw), lines


@pytest.mark.parametrize("kalman", [True, False])
def test_the_follower_behind_the_layer_gives_its_own_records(kalman):
    """Seen, coasting, blind past the coast limit, seen again: every row and duty as the bare Follower's."""
    frames = [_ball(50), _ball(52), BLANK, BLANK, BLANK, _ball(30), _ball(31)]
    times = [0.0, 0.07, 0.13, 2.0, 4.5, 4.6, 4.67]
    bare, wrapped = Follower(PARAMS, kalman=kalman), Follower(PARAMS, kalman=kalman)
    layer, lines = _layer(wrapped)
    for frame, t_s in zip(frames, times):
        want, got = bare.step(frame, t_s), layer.step(frame, t_s)
        assert got.record == want.record and got[:2] == want[:2]
    assert not lines and layer.fault is None
    assert isinstance(wrapped, Controller)


def test_duties_are_clipped_to_the_unit_interval():
    layer, lines = _layer(Fixed(Command(1.7, -0.25)))
    command = layer.step(_ball(), 0.0)
    assert command[:2] == (1.0, 0.0)
    assert (command.record.duty_left, command.record.duty_right) == (1.0, 0.0)
    assert not lines


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_duty_that_is_not_finite_stops_the_motors_for_good(bad):
    controller = Fixed(Command(0.4, bad))
    layer, lines = _layer(controller)
    for t_s in (0.0, 0.07, 0.13):
        command = layer.step(_ball(), t_s)
        assert command[:2] == (0.0, 0.0) and command.record.stop_reason == STOP_NOT_FINITE
    assert controller.calls == 1, "a tripped layer does not ask the controller again"
    assert len(lines) == 1 and "test" in lines[0] and "not finite" in lines[0] and "\n" not in lines[0]
    assert layer.stop_reason == STOP_NOT_FINITE


def test_an_exception_is_one_logged_line_and_a_stop(caplog):
    def boom(frame, t_s):
        raise ZeroDivisionError("gain over\nzero")

    layer = SafeController(Fixed(boom), PARAMS, name="mine.py:make")
    with caplog.at_level(logging.ERROR, logger="controller"):
        command = layer.step(_ball(), 0.5)
        layer.step(_ball(), 0.6)
    assert command[:2] == (0.0, 0.0) and command.record.stop_reason == STOP_CONTROLLER_ERROR
    assert [r.getMessage() for r in caplog.records] == [
        "safe stop: controller mine.py:make: step at t_s=0.500 s raised ZeroDivisionError: gain over zero; motors off"]
    assert caplog.records[0].exc_info is None, "no traceback"


@pytest.mark.parametrize("reply", ["go", None, (0.3,), Command("fast", 0.2), {"duty_left": 1}])
def test_a_reply_that_is_not_a_command_is_a_controller_error(reply):
    layer, lines = _layer(Fixed(reply))
    command = layer.step(_ball(), 0.0)
    assert command[:2] == (0.0, 0.0) and command.record.stop_reason == STOP_CONTROLLER_ERROR
    assert len(lines) == 1


def test_a_pair_of_numbers_is_a_command():
    layer, _ = _layer(Fixed((0.25, np.float32(0.5))))
    assert layer.step(_ball(), 0.0)[:2] == (0.25, 0.5)


def test_the_coast_limit_cannot_be_switched_off():
    """A controller driving blind is stopped past max_coast_s, and drives again once the ball is back."""
    layer, lines = _layer(Fixed(Command(0.5, 0.5)))
    limit_s = PARAMS.tracker.max_coast_s
    assert layer.step(_ball(), 0.0)[:2] == (0.5, 0.5)
    assert layer.step(BLANK, limit_s)[:2] == (0.5, 0.5)
    blind = layer.step(BLANK, limit_s + 0.1)
    assert blind[:2] == (0.0, 0.0) and blind.record.stop_reason == STOP_COAST_LIMIT
    back = layer.step(_ball(), limit_s + 0.2)
    assert back[:2] == (0.5, 0.5) and back.record.stop_reason == ""
    assert not lines and layer.fault is None


def test_a_foreign_row_has_the_layers_detection_and_the_controllers_columns():
    frame = _ball(20)
    layer, lines = _layer(Fixed(Command(0.2, 0.3, columns={"kf_range_m": 1.25, "gain": 2, "seen": True})))
    command = layer.step(frame, 0.0)
    ball, record = detect(frame, PARAMS), command.record
    assert (record.visible, record.x_px, record.range_m, record.area_px) == (
        ball.visible, ball.x_px, ball.range_m, ball.area_px)
    assert record.kf_range_m == 1.25 and math.isnan(record.kf_angle_deg) and math.isnan(record.throttle_duty)
    assert (record.t_s, record.frame, record.duty_left, record.duty_right) == (0.0, 0, 0.2, 0.3)
    assert command.columns == {"gain": 2.0, "seen": True} and layer.extra_columns == ("gain", "seen")
    assert set(layer.extra_columns).isdisjoint(COLUMNS) and not lines


def test_the_first_step_fixes_the_extra_columns():
    replies = iter([Command(0.1, 0.1, columns={"a": 1.0, "b": 2.0}), Command(0.1, 0.1, columns={"a": 3.0}),
                    Command(0.1, 0.1, columns={"a": 1.0, "c": 5.0})])
    layer, lines = _layer(Fixed(lambda f, t: next(replies)))
    assert layer.step(_ball(), 0.0).columns == {"a": 1.0, "b": 2.0}
    second = layer.step(_ball(), 0.1).columns
    assert second["a"] == 3.0 and math.isnan(second["b"])
    third = layer.step(_ball(), 0.2)
    assert third.record.stop_reason == STOP_CONTROLLER_ERROR and "'c'" in lines[0]
    assert list(third.columns) == ["a", "b"]


@pytest.mark.parametrize("columns, word", [({"t_s": 1.0}, "t_s"), ({"true_range_m": 1.0}, "true_range_m"),
                                           ({"area_px": "many"}, "area_px"), ({"x": "text"}, "'x'")])
def test_columns_a_controller_may_not_give(columns, word):
    layer, lines = _layer(Fixed(Command(0.1, 0.1, columns=columns)), reserved=("true_range_m",))
    assert layer.step(_ball(), 0.0).record.stop_reason == STOP_CONTROLLER_ERROR
    assert word in lines[0]


def test_the_frame_is_read_only_for_the_controller():
    def paint(frame, t_s):
        frame[:] = 0
        return Command(0.5, 0.5)

    frame = _ball()
    layer, lines = _layer(Fixed(paint))
    assert layer.step(frame, 0.0).record.stop_reason == STOP_CONTROLLER_ERROR
    assert np.array_equal(frame, _ball()) and "read-only" in lines[0]


def test_reset_clears_a_fault_and_resets_the_controller():
    controller = Fixed(Command(math.nan, 0.0))
    layer, lines = _layer(controller)
    layer.step(_ball(), 0.0)
    controller.reply = Command(0.3, 0.3)
    layer.reset()
    assert layer.fault is None and controller.resets == 2
    assert layer.step(_ball(), 0.0)[:2] == (0.3, 0.3) and len(lines) == 1


def test_a_reset_that_raises_is_a_fault():
    class BadReset(Fixed):
        def reset(self):
            raise RuntimeError("no")

    layer, lines = _layer(BadReset(Command(0.3, 0.3)))
    assert layer.step(_ball(), 0.0)[:2] == (0.0, 0.0)
    assert "reset raised RuntimeError: no" in lines[0]


def test_a_broken_frame_is_the_hosts_error_not_the_controllers():
    controller = Fixed(Command(0.3, 0.3))
    layer, lines = _layer(controller)
    with pytest.raises(ValueError, match=r"shape \(H, W, 3\)"):
        layer.step(np.zeros((60, 80), np.uint8), 0.0)
    assert controller.calls == 0 and layer.fault is None and not lines
