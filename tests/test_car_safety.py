"""controller/car/safety.py through the main loop: every safe stop it makes, timed on the pins.

Each case checks that both PWM outputs went to 0 (and stayed there) within one loop
period of the event, that the error LED is lit and that the log says why.
"""
import dataclasses
import logging
import math
import os
import signal
import threading
import time

import numpy as np
import pytest

from controller.car.safety import SafetyGuard, Watchdog
from controller.follower import Follower
from controller.params import preset
from tests.car_support import LOOP_PERIOD_S, SCHEDULER_SLACK_S, Board, ScriptedCamera, make_car

WATCHDOG_S = 0.5


@pytest.fixture
def board():
    b = Board()
    yield b
    b.close()


@pytest.fixture
def logs(caplog):
    caplog.set_level(logging.INFO, logger="controller.car")
    return caplog


@pytest.fixture
def run_dir(real_runs):
    return real_runs / "leftTurnKalman"


def assert_faulted(board, logs, why):
    assert board.led("error")
    assert not board.led("active") and not board.led("left_turn") and not board.led("right_turn")
    stops = [r.getMessage() for r in logs.records if r.getMessage().startswith("safe stop")]
    assert len(stops) == 1 and stops[0].startswith(f"safe stop: {why}"), stops  # said once, saying why


def test_an_exception_in_the_loop_stops_both_motors_at_once(board, logs, run_dir):
    logs.set_level(logging.DEBUG, logger="controller.car")
    camera = ScriptedCamera(run_dir, error_at=10)
    assert make_car(board, camera).run() == 1
    latency_s = board.stopped_at(camera.failed_at) - camera.failed_at
    assert latency_s < SCHEDULER_SLACK_S  # measured 0.15 ms median when idle
    assert_faulted(board, logs, "RuntimeError: camera: capture timed out")
    with_traceback = [r.levelno for r in logs.records if r.exc_info]
    assert with_traceback == [logging.DEBUG]  # the safe stop is one ERROR line; the whole story at DEBUG only


def test_a_broken_frame_stops_both_motors_at_once(board, logs, run_dir):
    camera = ScriptedCamera(run_dir, bad_frame_at=10)  # grey (60, 80): Follower.step raises ValueError
    assert make_car(board, camera).run() == 1
    t_bad = camera.returned_at[-1]
    assert board.stopped_at(t_bad) - t_bad < SCHEDULER_SLACK_S  # measured 0.19 ms median when idle
    assert_faulted(board, logs, "ValueError")


def test_no_frame_for_the_watchdog_time_stops_both_motors(board, logs, run_dir):
    during_stall = {}

    def look():
        during_stall.update(pwm=board.pwm(), error=board.led("error"), active=board.led("active"))

    camera = ScriptedCamera(run_dir, stall_at=10, stall_s=1.0,
                            on_read=lambda i: i == 10 and threading.Timer(0.8, look).start())
    assert board.car.watchdog_s == WATCHDOG_S
    assert make_car(board, camera).run() == 1
    t_last = camera.returned_at[9]
    silence_s = board.stopped_at(t_last) - t_last
    # Never early, late only by the scheduler; stopped before the look 0.8 s into the 1 s stall either way.
    assert WATCHDOG_S - 0.01 <= silence_s <= WATCHDOG_S + SCHEDULER_SLACK_S
    assert during_stall == {"pwm": (0.0, 0.0), "error": True, "active": False}  # while the camera hangs
    assert len(camera.returned_at) == 11  # the frame after the stall was not driven
    assert_faulted(board, logs, "no camera frame for 0.5")


def test_a_slow_but_steady_camera_does_not_trip_the_watchdog(board, logs, run_dir):
    camera = ScriptedCamera(run_dir, period_s=0.8 * WATCHDOG_S, n_frames=4)
    assert make_car(board, camera).run() == 0
    assert not board.led("error")
    assert "safe stop" not in logs.text


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_both_motors_within_a_loop_period(board, logs, run_dir, sig):
    sent = []

    def send():
        sent.append(time.monotonic())
        os.kill(os.getpid(), sig)

    handler_before = signal.getsignal(sig)
    timer = threading.Timer(0.5, send)
    timer.start()
    camera = ScriptedCamera(run_dir)
    assert make_car(board, camera).run() == 0  # asked to stop: not a failure for systemd
    timer.join()
    assert board.stopped_at(sent[0]) - sent[0] < LOOP_PERIOD_S + SCHEDULER_SLACK_S
    assert len(camera.returned_at) < 20
    assert_faulted(board, logs, f"{sig.name} received")
    assert signal.getsignal(sig) is handler_before


def test_a_signal_while_waiting_for_start_ends_the_run(board, logs, run_dir):
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    t0 = time.monotonic()
    assert make_car(board, ScriptedCamera(run_dir), wait_for_start=True).run() == 0
    assert time.monotonic() - t0 < 0.2 + 0.3
    timer.join()
    assert board.pin(12).changes == board.pin(13).changes == []
    assert "safe stop: SIGTERM received" in logs.text


class MiscalibratedFollower(Follower):
    """The real controller with a bug injected from frame 10 on: a left duty out of [0, 1]."""

    def __init__(self, bad_duty):
        super().__init__(preset("flown2019"))
        self.bad_duty = bad_duty
        self.bad_at = None

    def step(self, frame, t_s):
        cmd = super().step(frame, t_s)
        if cmd.record.frame < 10:
            return cmd
        self.bad_at = self.bad_at or time.monotonic()
        return cmd._replace(duty_left=self.bad_duty)


@pytest.mark.parametrize("bad_duty", [math.nan, math.inf])
def test_a_duty_that_is_not_finite_stops_both_motors(board, logs, run_dir, bad_duty):
    followers = []

    def make_follower():
        followers.append(MiscalibratedFollower(bad_duty))
        return followers[-1]

    assert make_car(board, ScriptedCamera(run_dir), make_follower=make_follower).run() == 1
    t_bad = followers[0].bad_at
    assert board.stopped_at(t_bad) - t_bad < SCHEDULER_SLACK_S  # measured 0.10 ms median when idle
    for bcm in (12, 13):
        assert all(0.0 <= v <= 1.0 for _, v in board.pin(bcm).changes)  # the bad value never reached a pin
    assert_faulted(board, logs, "controller ")
    assert "are not finite" in logs.text


@pytest.mark.parametrize("bad_duty", [1.5, -0.2])
def test_a_duty_outside_0_1_is_clipped_by_the_safety_layer(board, logs, run_dir, bad_duty):
    camera = ScriptedCamera(run_dir, n_frames=20)
    assert make_car(board, camera, make_follower=lambda: MiscalibratedFollower(bad_duty)).run() == 0
    pwm = [v for bcm in (12, 13) for _, v in board.pin(bcm).changes]  # the enable pins
    assert pwm and all(0.0 <= v <= 1.0 for v in pwm) and min(1.0, max(0.0, bad_duty)) in pwm
    assert "safe stop" not in logs.text


def test_motors_stay_off_until_the_first_frame(board, run_dir):
    camera = ScriptedCamera(run_dir, first_delay_s=0.3, n_frames=5)
    t0 = time.monotonic()
    assert make_car(board, camera).run() == 0
    for bcm in (12, 13):
        first_t, first_v = board.pin(bcm).changes[0]
        assert first_t >= camera.returned_at[0] > t0 + 0.29
        assert first_v > 0


def test_motors_stay_off_until_the_start_button_and_after_exit(board, run_dir):
    pressed = []

    def press():
        pressed.append(time.monotonic())
        board.press("start_stop")

    threading.Timer(0.3, press).start()
    assert make_car(board, ScriptedCamera(run_dir, n_frames=5), wait_for_start=True).run() == 0
    for bcm in (12, 13):
        assert board.pin(bcm).changes[0][0] >= pressed[0]
        assert board.pin(bcm).changes[-1][1] == 0.0
    assert board.pwm() == (0.0, 0.0)
    assert not any(board.pin(b).state for b in (6, 22, 23, 24))
    assert not board.led("active") and not board.led("ready") and not board.led("error")
    board.close()
    assert board.pwm() == (0.0, 0.0)


def test_the_guard_refuses_commands_after_a_trip_until_armed(board, logs):
    guard = SafetyGuard(board.drive, board.panel)
    guard.arm()
    guard.command(0.5, 0.9)
    assert board.pwm() == (0.5, 0.9) and board.led("left_turn") and board.led("active")
    guard.trip("test")
    with pytest.raises(RuntimeError, match="test"):
        guard.command(0.5, 0.9)
    assert board.pwm() == (0.0, 0.0) and board.led("error") and not board.led("left_turn")
    guard.arm()
    assert not board.led("error")
    guard.command(0.3, 0.3)
    assert board.pwm() == (0.3, 0.3)


def test_the_watchdog_fires_once_per_arming_and_only_when_starved():
    fired = []
    watchdog = Watchdog(0.3, lambda silence_s: fired.append((time.monotonic(), silence_s)))
    try:
        watchdog.arm()
        for _ in range(10):  # fed every 0.05 s for 0.5 s: quiet
            time.sleep(0.05)
            t_before_last_feed = time.monotonic()
            watchdog.feed()
        assert fired == []
        time.sleep(0.6)
        assert len(fired) == 1  # once, though starved for twice the timeout
        fired_at_s, silence_s = fired[0]
        # never early (the last feed came after t_before_last_feed); late only by scheduling
        assert 0.3 <= silence_s <= 0.3 + 0.2
        assert 0.3 <= fired_at_s - t_before_last_feed <= 0.3 + 0.2
        watchdog.arm()
        watchdog.disarm()
        time.sleep(0.4)
        assert len(fired) == 1  # disarmed: silent
    finally:
        watchdog.close()


class BlindfoldedCamera(ScriptedCamera):
    """The recorded run with frames ``blind`` (a range) replaced by a plain grey: no ball to see."""

    def __init__(self, run_dir, blind, **options):
        super().__init__(run_dir, **options)
        self.blind = blind

    def read(self):
        frame = super().read()
        if self.next - 1 in self.blind:
            return frame._replace(rgb=np.full_like(frame.rgb, 50))
        return frame


def test_a_coast_stop_stops_the_motors_lights_both_turn_signals_and_is_no_fault(board, logs, run_dir):
    # Frames 5-24 blind (logged t_s 0.60-2.42 s); the last sighting at 0.47 s and max_coast_s 0.5 s:
    # frame 9 (1.00 s) is the first to stop, and the ball is back at frame 25.
    params = preset("flown2019")
    params = dataclasses.replace(params, tracker=dataclasses.replace(params.tracker, max_coast_s=0.5))
    seen = {}

    def look(i):  # frame i is asked for: the board shows the command of frame i - 1
        seen[i - 1] = (board.pwm(), board.led("left_turn"), board.led("right_turn"), board.led("active"),
                       board.led("error"))

    camera = BlindfoldedCamera(run_dir, range(5, 25), n_frames=32, period_s=0.01, on_read=look)
    assert make_car(board, camera, make_follower=lambda: Follower(params)).run() == 0
    stopped = [i for i, (pwm, *_) in seen.items() if pwm == (0.0, 0.0) and i >= 0]
    assert stopped == list(range(9, 25))
    for i in stopped:
        assert seen[i][1:] == (True, True, True, False)  # both turn signals, still active, no error
    assert max(seen[25][0]) > 0.0 and not (seen[25][1] and seen[25][2])
    messages = [r.getMessage() for r in logs.records]
    assert "ball out of sight too long: motors stopped until it is seen again" in messages
    assert "ball seen again: driving" in messages and not any(m.startswith("safe stop") for m in messages)


class NumbOnFrame10(Follower):
    """The real controller with a bug injected at frame 10: a step that says its state is not finite."""

    def __init__(self):
        super().__init__(preset("flown2019"))
        self.bad_at = None

    def step(self, frame, t_s):
        cmd = super().step(frame, t_s)
        if cmd.record.frame != 10:
            return cmd
        self.bad_at = time.monotonic()
        return cmd._replace(duty_left=0.0, duty_right=0.0,
                            record=dataclasses.replace(cmd.record, stop_reason="not_finite"))


def test_a_controller_state_that_is_not_finite_is_a_safe_stop(board, logs, run_dir):
    followers = []

    def make_follower():
        followers.append(NumbOnFrame10())
        return followers[-1]

    assert make_car(board, ScriptedCamera(run_dir), make_follower=make_follower).run() == 1
    t_bad = followers[0].bad_at
    assert board.stopped_at(t_bad) - t_bad < SCHEDULER_SLACK_S
    assert_faulted(board, logs, "the controller's estimate is not finite (NaN or inf)")
