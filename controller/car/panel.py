"""The status LEDs and the buttons of the car's circuit board (report Section III, items 8-9)."""
from __future__ import annotations

from typing import Any, Callable, Optional

from controller.car.config import CarParams, options_for
from controller.car.deps import require

_CAR = CarParams()
"""The pins' and timings' defaults: ``CarParams``' (the 2019 car's)."""


class Panel:
    """Five LEDs and two buttons.

    LEDs: ``left_turn`` / ``right_turn``, the side the car is commanded to turn to, both
    lit while the car has stopped to wait for a ball out of sight too long (``show_search``);
    ``error``, a safe stop (lit until the next start); ``ready``, the software is up;
    ``active``, the controller drives the motors. Buttons: a press of start/stop calls
    ``when_start_stop``; holding shutdown for ``long_press_s`` calls ``when_shutdown``.

    >>> from gpiozero.pins.mock import MockFactory, MockPWMPin
    >>> panel = Panel(pin_factory=MockFactory(pin_class=MockPWMPin))
    >>> panel.show_turn(0.4, 0.9); panel.left_turn.is_lit, panel.right_turn.is_lit
    (True, False)
    >>> panel.close()
    """

    def __init__(self, *, left_turn_led_pin: int = _CAR.left_turn_led_pin,
                 right_turn_led_pin: int = _CAR.right_turn_led_pin, error_led_pin: int = _CAR.error_led_pin,
                 ready_led_pin: int = _CAR.ready_led_pin, active_led_pin: int = _CAR.active_led_pin,
                 start_stop_button_pin: int = _CAR.start_stop_button_pin,
                 shutdown_button_pin: int = _CAR.shutdown_button_pin, buttons_pull_up: bool = _CAR.buttons_pull_up,
                 button_bounce_s: float = _CAR.button_bounce_s, long_press_s: float = _CAR.long_press_s,
                 turn_led_min_duty_diff: float = _CAR.turn_led_min_duty_diff, pin_factory: Any = None) -> None:
        gpiozero = require("gpiozero")
        self._leds: list[Any] = []
        self._buttons: list[Any] = []

        def led(pin: int) -> Any:
            self._leds.append(gpiozero.LED(pin, pin_factory=pin_factory))
            return self._leds[-1]

        def button(pin: int, **hold: float) -> Any:
            self._buttons.append(gpiozero.Button(pin, pull_up=buttons_pull_up, bounce_time=button_bounce_s or None,
                                                 pin_factory=pin_factory, **hold))
            return self._buttons[-1]

        try:
            self.left_turn = led(left_turn_led_pin)
            self.right_turn = led(right_turn_led_pin)
            self.error = led(error_led_pin)
            self.ready = led(ready_led_pin)
            self.active = led(active_led_pin)
            self.start_stop_button = button(start_stop_button_pin)
            self.shutdown_button = button(shutdown_button_pin, hold_time=long_press_s)
        except BaseException:
            self.close()
            raise
        self.turn_led_min_duty_diff = turn_led_min_duty_diff
        self.when_start_stop: Optional[Callable[[], None]] = None
        self.when_shutdown: Optional[Callable[[], None]] = None
        self.start_stop_button.when_pressed = lambda: self._call(self.when_start_stop)
        self.shutdown_button.when_held = lambda: self._call(self.when_shutdown)

    @classmethod
    def from_params(cls, car: CarParams, *, pin_factory: Any = None) -> "Panel":
        """The panel on ``car``'s pins and timings."""
        return cls(**options_for(cls, car), pin_factory=pin_factory)

    @staticmethod
    def _call(callback: Optional[Callable[[], None]]) -> None:
        if callback is not None:
            callback()

    def show_turn(self, duty_left: float, duty_right: float) -> None:
        """Light the turn signal of the commanded side: the side whose wheels are slower."""
        diff = duty_right - duty_left
        self.left_turn.value = diff > self.turn_led_min_duty_diff
        self.right_turn.value = -diff > self.turn_led_min_duty_diff

    def show_search(self) -> None:
        """Both turn signals lit: stopped after coasting blind too long, waiting for the ball."""
        self.left_turn.on()
        self.right_turn.on()

    def clear_turn(self) -> None:
        """Both turn signals off."""
        self.left_turn.off()
        self.right_turn.off()

    def close(self) -> None:
        """All LEDs off, pins released (again: nothing)."""
        for led in self._leds:
            if not led.closed:
                led.off()
                led.close()
        for button in self._buttons:
            button.close()
