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

from controller.fields import check_fields, flag, integer, number, replace_from_table, words
from controller.frame_size import FRAME_HEIGHT_PX, FRAME_WIDTH_PX
from controller.params import BASE_PRESET, OTHER_OWNERS, Params, ParamsFile, read_params_file
from controller.params_choice import ParamsChoice, choose_params

TABLE = "car"
"""The car's table of a params file (one of the tables the controller leaves to its owners)."""
assert TABLE in OTHER_OWNERS
BCM_PINS = (0, 27)
"""Lowest and highest GPIO number (BCM) on the Pi's 40-pin header."""


def _pin(default: int) -> Any:
    """A field holding a BCM pin number of the car's circuit board (report Section III)."""
    return integer(default, "BCM", *BCM_PINS, "Section III")


@dataclass(frozen=True)
class CarParams:
    """Pins (BCM numbers), PWM, buttons, camera and safety timings of the follower car.

    The default pin map is the 2019 car's.

    >>> CarParams().left_pwm_pin, CarParams(watchdog_s=0.3).watchdog_s
    (12, 0.3)
    """

    left_pwm_pin: int = _pin(12)
    """L293D enable of the left wheel pair (EN 1,2): the PWM duty."""
    right_pwm_pin: int = _pin(13)
    """L293D enable of the right wheel pair (EN 3,4): the PWM duty."""
    left_forward_pin: int = _pin(6)
    """L293D input driven high to turn the left wheels forward."""
    left_backward_pin: int = _pin(22)
    """L293D input driven high to turn the left wheels backward (held low: Eq. 21 never reverses)."""
    right_forward_pin: int = _pin(23)
    """L293D input driven high to turn the right wheels forward."""
    right_backward_pin: int = _pin(24)
    """L293D input driven high to turn the right wheels backward (held low)."""
    pwm_frequency_hz: float = number(100.0, "Hz", 0, 10_000, "Section III", low_open=True)
    """PWM frequency on the enable pins."""
    left_turn_led_pin: int = _pin(4)
    """LED lit while the car is commanded to turn left (left duty below the right)."""
    right_turn_led_pin: int = _pin(9)
    """LED lit while the car is commanded to turn right."""
    error_led_pin: int = _pin(5)
    """LED lit from a safe stop (a fault) until the next start."""
    ready_led_pin: int = _pin(16)
    """LED lit while the software is up."""
    active_led_pin: int = _pin(26)
    """LED lit while the controller drives the motors."""
    start_stop_button_pin: int = _pin(21)
    """Button that starts and stops the controller."""
    shutdown_button_pin: int = _pin(14)
    """Button that, held for ``long_press_s``, runs ``shutdown_command``."""
    buttons_pull_up: bool = flag(True, "Section III")
    """Buttons connect their pin to ground (internal pull-up); False: to 3.3 V (pull-down)."""
    button_bounce_s: float = number(0.05, "s", 0, 1, "Section III")
    """Contact bounce ignored after a button edge."""
    long_press_s: float = number(3.0, "s", 0, 60, "Section III", low_open=True)
    """How long the shutdown button must be held."""
    shutdown_command: tuple[str, ...] = words(("systemctl", "poweroff"), "Section III")
    """Run (no shell) on a long press of shutdown; a dry run only prints it."""
    shutdown_timeout_s: float = number(30.0, "s", 0, 600, "Section III", low_open=True)
    """The shutdown command is killed, and the failure logged, when it has not ended after this long."""
    turn_led_min_duty_diff: float = number(0.05, "duty", 0, 1, "Section III")
    """A turn signal lights when the two duties differ by more than this."""
    camera_width_px: int = integer(FRAME_WIDTH_PX, "px", 1, 4096, "Section V")
    """Frame width delivered to the controller (the report's 80x60, Section V: ``controller.frame_size``)."""
    camera_height_px: int = integer(FRAME_HEIGHT_PX, "px", 1, 4096, "Section V")
    """Frame height delivered to the controller."""
    camera_rate_hz: float = number(30.0, "Hz", 0, 1000, "Section V", low_open=True)
    """Fixed sensor frame rate; above the loop's 10-15 Hz so the loop, not the camera, sets the pace."""
    watchdog_s: float = number(0.5, "s", 0, 10, "Section V", low_open=True)
    """Safe stop when no camera frame has come for this long while the controller drives."""

    def __post_init__(self) -> None:
        validate_car(self)


PIN_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(CarParams) if f.name.endswith("_pin"))


def validate_car(car: CarParams) -> None:
    """Raise ``ValueError`` naming the first bad field of ``car``: its bound (field metadata), then a pin used twice."""
    check_fields(car, "car")
    seen: dict[int, str] = {}
    for name in PIN_FIELDS:
        pin = getattr(car, name)
        if pin in seen:
            raise ValueError(f"car.{name}: BCM {pin} is already car.{seen[pin]}")
        seen[pin] = name


def options_for(device: Callable[..., Any], car: CarParams) -> dict[str, Any]:
    """The keyword options of ``device`` that are fields of ``car``, with ``car``'s values."""
    names = {f.name for f in fields(CarParams)} & set(inspect.signature(device).parameters)
    return {name: getattr(car, name) for name in names}


def car_params_from_dict(values: Any, base: Optional[CarParams] = None) -> CarParams:
    """CarParams from the ``[car]`` table; missing keys keep ``base``'s values."""
    return replace_from_table(base or CarParams(), TABLE, values)


def car_params_of(file: Optional[ParamsFile]) -> CarParams:
    """The ``[car]`` table of a params file read once (the defaults without a file or a table).

    Raises ``ValueError`` naming the file and the bad entry.
    """
    return CarParams() if file is None else file.owned(TABLE, car_params_from_dict)


def choose_checked(params_path: Optional[str | Path], preset_name: Optional[str], default_preset: str = BASE_PRESET,
                   recorded: Optional[Path] = None) -> tuple[ParamsChoice, CarParams]:
    """``choose_params`` with the chosen file's ``[car]`` table checked (and built) as ``follower-car run``
    builds it, so that a file the car would refuse is refused by every command."""
    choice = choose_params(params_path, preset_name, default_preset, recorded)
    return choice, car_params_of(choice.file)


def load_config(path: str | Path, base: Optional[Params] = None) -> tuple[Params, CarParams]:
    """The controller's params (on top of the file's preset line, else ``base``) and the ``[car]`` table of one file.

    Raises ``ValueError`` naming the file and the bad entry.
    """
    file = read_params_file(path)
    return file.params(base), car_params_of(file)
