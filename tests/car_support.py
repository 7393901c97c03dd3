"""Hardware seams for the car tests (no tests here).

Only the hardware is stood in for: gpiozero's own mock pins (a subclass of ``MockPWMPin``
that also stamps each change with the monotonic time, to measure stop latencies) and a
camera that plays a recorded run at a fixed frame period and can fail the way a camera
does (raise, stall, deliver a broken frame).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from gpiozero.pins.mock import MockFactory, MockPWMPin

from controller.car.camera import Frame, SourceEnded
from controller.car.config import CarParams
from controller.car.drive import L293DDrive
from controller.car.gpio import PI_ZERO_W_REVISION
from controller.car.loop import Car
from controller.car.panel import Panel
from controller.car.safety import SafetyGuard
from controller.follower import Follower
from controller.params import preset
from controller.runlog import load_run

LOOP_PERIOD_S = 0.05
"""The test cameras' frame period: 20 Hz, faster than the car's 10-15 Hz loop (report Section V)."""
SCHEDULER_SLACK_S = 0.25
"""What a loaded 2-core machine may add to a stop that takes under a millisecond when idle (84 ms seen on CI)."""

TEST_CAR = CarParams(long_press_s=0.2, button_bounce_s=0.0)
"""The default pin map with a short long-press, so that the button tests are quick."""


class ClockedPWMPin(MockPWMPin):
    """gpiozero's PWM mock pin that also keeps ``changes``: (monotonic time, value) of every change."""

    def __init__(self, factory, info):
        self.changes: list[tuple[float, float]] = []
        super().__init__(factory, info)

    def _change_state(self, value):
        changed = super()._change_state(value)
        if changed:
            self.changes.append((time.monotonic(), float(value)))
        return changed


class Board:
    """The car's circuit board on mock pins: the L293D drive and (unless not wanted) the panel and
    the guard, wired as ``car`` says. (Closing a panel takes 0.2 s: gpiozero joins each button's
    hold thread, which polls every 0.1 s.)"""

    def __init__(self, car: CarParams = TEST_CAR, *, with_panel: bool = True) -> None:
        self.car = car
        self.factory = MockFactory(revision=PI_ZERO_W_REVISION, pin_class=ClockedPWMPin)
        self.drive = L293DDrive.from_params(car, pin_factory=self.factory)
        self.panel = Panel.from_params(car, pin_factory=self.factory) if with_panel else None
        self.guard = SafetyGuard(self.drive, self.panel) if with_panel else None

    def pin(self, bcm: int) -> ClockedPWMPin:
        return self.factory.pin(bcm)

    def pwm(self) -> tuple[float, float]:
        return (self.pin(self.car.left_pwm_pin).state, self.pin(self.car.right_pwm_pin).state)

    def led(self, name: str) -> bool:
        return bool(self.pin(getattr(self.car, f"{name}_led_pin")).state)

    def press(self, button: str, hold_s: float = 0.0) -> None:
        """Press (and hold) a button wired to ground, as the 2019 car's are."""
        pin = self.pin(getattr(self.car, f"{button}_button_pin"))
        pin.drive_low()
        time.sleep(hold_s)
        pin.drive_high()

    def stopped_at(self, t_event: float) -> float:
        """When both PWM outputs went from driving to 0 at or after ``t_event``; asserts they stayed at 0."""
        times = []
        for bcm in (self.car.left_pwm_pin, self.car.right_pwm_pin):
            changes = self.pin(bcm).changes
            i = next((k for k, (t, v) in enumerate(changes) if t >= t_event and v == 0.0), None)
            assert i is not None and i > 0 and changes[i - 1][1] > 0, f"BCM {bcm} did not stop: {changes[-3:]}"
            assert all(v == 0.0 for _, v in changes[i:]), f"BCM {bcm} restarted: {changes[i:]}"
            times.append(changes[i][0])
        return max(times)

    def close(self) -> None:
        if self.panel is not None:
            self.panel.close()
        self.drive.close()


@dataclass
class ScriptedCamera:
    """Plays a recorded run at ``period_s`` per frame, with its logged ``t_s``; at chosen frames it
    raises ``error``, stalls for ``stall_s``, or delivers ``bad_frame`` instead. ``on_read(i)`` runs
    when frame ``i`` is asked for (to look at the board while the loop waits for the camera)."""

    run_dir: Path
    period_s: float = LOOP_PERIOD_S
    error_at: Optional[int] = None
    error: Exception = field(default_factory=lambda: RuntimeError("camera: capture timed out"))
    stall_at: Optional[int] = None
    stall_s: float = 0.0
    bad_frame_at: Optional[int] = None
    bad_frame: np.ndarray = field(default_factory=lambda: np.zeros((60, 80), np.uint8))
    on_read: Optional[Callable[[int], None]] = None
    first_delay_s: float = 0.0
    n_frames: Optional[int] = None
    """Play only this many frames."""

    def __post_init__(self) -> None:
        run = load_run(self.run_dir)
        self.camera, self.t_s = run.camera, run.log["t_s"][: self.n_frames]
        self.next = 0
        self.returned_at: list[float] = []
        self.failed_at: Optional[float] = None

    def read(self) -> Frame:
        i = self.next
        if self.on_read is not None:
            self.on_read(i)
        if i >= len(self.t_s):
            raise SourceEnded("all frames played")
        time.sleep(self.first_delay_s if i == 0 else self.period_s)
        if i == self.stall_at:
            time.sleep(self.stall_s)
        if i == self.error_at:
            self.failed_at = time.monotonic()
            raise self.error
        self.next += 1
        rgb = self.bad_frame if i == self.bad_frame_at else self.camera[i]
        self.returned_at.append(time.monotonic())
        return Frame(rgb, float(self.t_s[i]))

    def close(self) -> None:
        pass


def make_car(board: Board, camera, *, make_follower: Optional[Callable[[], Follower]] = None, **options) -> Car:
    """The car on ``board`` with the flown 2019 parameters (the recorded runs' own)."""
    return Car(camera, board.guard, make_follower or (lambda: Follower(preset("flown2019"))),
               watchdog_s=board.car.watchdog_s, **options)
