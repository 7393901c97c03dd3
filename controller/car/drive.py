"""The two wheel pairs through the L293D (report Section III): PWM on the enables, direction on the inputs."""
from __future__ import annotations

from numbers import Real
from typing import Any

from controller.car.config import CarParams, options_for
from controller.car.deps import require

_CAR = CarParams()
"""The pins' defaults: ``CarParams``' (the 2019 car's wiring)."""


class DutyOutOfRange(ValueError):
    """A duty outside [0, 1] or NaN was commanded; both motors were stopped instead."""


class _Side:
    """One L293D channel pair: an enable pin (PWM) and two input pins (direction)."""

    def __init__(self, gpiozero: Any, pwm_pin: int, forward_pin: int, backward_pin: int,
                 frequency_hz: float, pin_factory: Any) -> None:
        self.enable = gpiozero.PWMOutputDevice(pwm_pin, initial_value=0.0, frequency=frequency_hz,
                                               pin_factory=pin_factory)
        self.forward = gpiozero.DigitalOutputDevice(forward_pin, initial_value=False, pin_factory=pin_factory)
        self.backward = gpiozero.DigitalOutputDevice(backward_pin, initial_value=False, pin_factory=pin_factory)

    def set(self, duty: float) -> None:
        if duty > 0.0:
            self.backward.off()
            self.forward.on()
            self.enable.value = duty
        else:
            self.stop()

    def stop(self) -> None:
        self.enable.value = 0.0
        self.forward.off()
        self.backward.off()

    def close(self) -> None:
        self.stop()
        for device in (self.enable, self.forward, self.backward):
            device.close()


def check_duty(name: str, duty: Any) -> float:
    """``duty`` as a float, or ``DutyOutOfRange`` when it is not a number in [0, 1]."""
    if isinstance(duty, bool) or not isinstance(duty, Real) or not 0.0 <= duty <= 1.0:  # NaN fails too
        raise DutyOutOfRange(f"{name}={duty!r} is outside [0, 1]")
    return float(duty)


class L293DDrive:
    """The L293D motor driver: each wheel pair's duty is the PWM on its enable pin.

    Duties are in [0, 1] and forward only (Eq. 21 never reverses): a positive duty drives
    the forward input high and the backward one low; duty 0 leaves the enable at 0 and
    both inputs low (the wheels coast). The motors are off from construction until the
    first ``set_duties`` and after ``stop`` and ``close``. A duty outside [0, 1] or NaN
    stops both motors and raises ``DutyOutOfRange``: nothing out of range reaches a pin.
    Not thread-safe by itself; ``SafetyGuard`` serialises its callers.

    >>> from gpiozero.pins.mock import MockFactory, MockPWMPin
    >>> drive = L293DDrive(pin_factory=MockFactory(pin_class=MockPWMPin))
    >>> drive.set_duties(0.5, 0.25); drive.duties
    (0.5, 0.25)
    >>> drive.close()
    """

    def __init__(self, *, left_pwm_pin: int = _CAR.left_pwm_pin, right_pwm_pin: int = _CAR.right_pwm_pin,
                 left_forward_pin: int = _CAR.left_forward_pin, left_backward_pin: int = _CAR.left_backward_pin,
                 right_forward_pin: int = _CAR.right_forward_pin, right_backward_pin: int = _CAR.right_backward_pin,
                 pwm_frequency_hz: float = _CAR.pwm_frequency_hz, pin_factory: Any = None) -> None:
        gpiozero = require("gpiozero")
        self._left = _Side(gpiozero, left_pwm_pin, left_forward_pin, left_backward_pin,
                           pwm_frequency_hz, pin_factory)
        try:
            self._right = _Side(gpiozero, right_pwm_pin, right_forward_pin, right_backward_pin,
                                pwm_frequency_hz, pin_factory)
        except BaseException:
            self._left.close()
            raise
        self._closed = False

    @classmethod
    def from_params(cls, car: CarParams, *, pin_factory: Any = None) -> "L293DDrive":
        """The drive on ``car``'s pins and PWM frequency."""
        return cls(**options_for(cls, car), pin_factory=pin_factory)

    def set_duties(self, duty_left: float, duty_right: float) -> None:
        """PWM duties of the left and right wheel pairs, each in [0, 1]."""
        try:
            left, right = check_duty("duty_left", duty_left), check_duty("duty_right", duty_right)
        except DutyOutOfRange as err:
            self.stop()
            raise DutyOutOfRange(f"{err}; both motors stopped") from None
        self._left.set(left)
        self._right.set(right)

    def stop(self) -> None:
        """Both enables to 0, all inputs low."""
        self._left.stop()
        self._right.stop()

    @property
    def duties(self) -> tuple[float, float]:
        """The duties the enable pins carry now."""
        return (self._left.enable.value, self._right.enable.value)

    def close(self) -> None:
        """Stop and release the pins (again: nothing)."""
        if not self._closed:
            self._closed = True
            self._left.close()
            self._right.close()
