"""The car's hardware constants (report Section III): pins, PWM, camera, timings.

They live in an optional ``[car]`` table of the same TOML params file as the controller's
stages; every value is validated and a bad one raises ``ValueError`` naming ``car.<field>``.

```toml
preset = "flown2019"
[car]
left_pwm_pin = 18
watchdog_s = 0.4
```
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Optional

from controller.params import Bound, Params, check_number, params_from_dict, replace_from_table
from controller.tomlfile import brief, load_toml

BCM_PINS = range(0, 28)
"""GPIO numbers (BCM) on the Pi's 40-pin header."""


@dataclass(frozen=True)
class CarParams:
    """Pins (BCM numbers), PWM, buttons, camera and safety timings of the follower car.

    The default pin map is the 2019 car's.

    >>> CarParams().left_pwm_pin, CarParams(watchdog_s=0.3).watchdog_s
    (12, 0.3)
    """

    left_pwm_pin: int = 12
    """L293D enable of the left wheel pair (EN 1,2): the PWM duty."""
    right_pwm_pin: int = 13
    """L293D enable of the right wheel pair (EN 3,4): the PWM duty."""
    left_forward_pin: int = 6
    """L293D input driven high to turn the left wheels forward."""
    left_backward_pin: int = 22
    """L293D input driven high to turn the left wheels backward (held low: Eq. 21 never reverses)."""
    right_forward_pin: int = 23
    """L293D input driven high to turn the right wheels forward."""
    right_backward_pin: int = 24
    """L293D input driven high to turn the right wheels backward (held low)."""
    pwm_frequency_hz: float = 100.0
    """PWM frequency on the enable pins."""
    left_turn_led_pin: int = 4
    """LED lit while the car is commanded to turn left (left duty below the right)."""
    right_turn_led_pin: int = 9
    """LED lit while the car is commanded to turn right."""
    error_led_pin: int = 5
    """LED lit from a safe stop (a fault) until the next start."""
    ready_led_pin: int = 16
    """LED lit while the software is up."""
    active_led_pin: int = 26
    """LED lit while the controller drives the motors."""
    start_stop_button_pin: int = 21
    """Button that starts and stops the controller."""
    shutdown_button_pin: int = 14
    """Button that, held for ``long_press_s``, runs ``shutdown_command``."""
    buttons_pull_up: bool = True
    """Buttons connect their pin to ground (internal pull-up); False: to 3.3 V (pull-down)."""
    button_bounce_s: float = 0.05
    """Contact bounce ignored after a button edge."""
    long_press_s: float = 3.0
    """How long the shutdown button must be held."""
    shutdown_command: tuple[str, ...] = ("systemctl", "poweroff")
    """Run (no shell) on a long press of shutdown; a dry run only prints it."""
    shutdown_timeout_s: float = 30.0
    """The shutdown command is killed, and the failure logged, when it has not ended after this long."""
    turn_led_min_duty_diff: float = 0.05
    """A turn signal lights when the two duties differ by more than this."""
    camera_width_px: int = 80
    """Frame width delivered to the controller (the report's 80x60, Section V)."""
    camera_height_px: int = 60
    """Frame height delivered to the controller."""
    camera_rate_hz: float = 30.0
    """Fixed sensor frame rate; above the loop's 10-15 Hz so the loop, not the camera, sets the pace."""
    watchdog_s: float = 0.5
    """Safe stop when no camera frame has come for this long while the controller drives."""

    def __post_init__(self) -> None:
        validate_car(self)


PIN_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(CarParams) if f.name.endswith("_pin"))


def _field(name: str) -> str:
    return f"car.{name}"


def _number(name: str, value: Any, *, low: float, low_open: bool, high: float) -> None:
    check_number(_field(name), value, Bound(low, high, low_open=low_open))


def _integer(name: str, value: Any, allowed: range) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{_field(name)}: expected an integer, got {brief(value)}")
    if value not in allowed:
        raise ValueError(f"{_field(name)}: must be in [{allowed.start}, {allowed.stop - 1}], got {brief(value)}")


def validate_car(car: CarParams) -> None:
    """Raise ``ValueError`` naming the first bad field of ``car``."""
    seen: dict[int, str] = {}
    for name in PIN_FIELDS:
        pin = getattr(car, name)
        _integer(name, pin, BCM_PINS)
        if pin in seen:
            raise ValueError(f"{_field(name)}: BCM {pin} is already {_field(seen[pin])}")
        seen[pin] = name
    _number("pwm_frequency_hz", car.pwm_frequency_hz, low=0.0, low_open=True, high=10_000.0)
    if not isinstance(car.buttons_pull_up, bool):
        raise ValueError(f"{_field('buttons_pull_up')}: expected true or false, got {brief(car.buttons_pull_up)}")
    _number("button_bounce_s", car.button_bounce_s, low=0.0, low_open=False, high=1.0)
    _number("long_press_s", car.long_press_s, low=0.0, low_open=True, high=60.0)
    command = car.shutdown_command
    if (not isinstance(command, tuple) or not command
            or not all(isinstance(word, str) and word for word in command)):
        raise ValueError(f"{_field('shutdown_command')}: expected a non-empty list of non-empty strings, "
                         f"got {brief(command)}")
    _number("shutdown_timeout_s", car.shutdown_timeout_s, low=0.0, low_open=True, high=600.0)
    _number("turn_led_min_duty_diff", car.turn_led_min_duty_diff, low=0.0, low_open=False, high=1.0)
    _integer("camera_width_px", car.camera_width_px, range(1, 4097))
    _integer("camera_height_px", car.camera_height_px, range(1, 4097))
    _number("camera_rate_hz", car.camera_rate_hz, low=0.0, low_open=True, high=1000.0)
    _number("watchdog_s", car.watchdog_s, low=0.0, low_open=True, high=10.0)


def options_for(device: Callable[..., Any], car: CarParams) -> dict[str, Any]:
    """The keyword options of ``device`` that are fields of ``car``, with ``car``'s values."""
    names = {f.name for f in fields(CarParams)} & set(inspect.signature(device).parameters)
    return {name: getattr(car, name) for name in names}


def car_params_from_dict(values: Any, base: Optional[CarParams] = None) -> CarParams:
    """CarParams from the ``[car]`` table; missing keys keep ``base``'s values."""
    return replace_from_table(base or CarParams(), "car", values)


def load_config(path: str | Path, base: Optional[Params] = None) -> tuple[Params, CarParams]:
    """The controller's params and the ``[car]`` table of one TOML file.

    Raises ``ValueError`` naming the file and the bad entry.
    """
    def build(data: dict[str, Any]) -> tuple[Params, CarParams]:
        data = dict(data)
        car_table = data.pop("car", {})
        return params_from_dict(data, base), car_params_from_dict(car_table)

    return load_toml(path, build, "params")
