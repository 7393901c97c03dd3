"""controller/car/config.py: the [car] table, its defaults and its validation."""
import dataclasses
import re

import pytest

from controller.car.config import CarParams, load_config, options_for
from controller.params import preset


def write(tmp_path, text):
    path = tmp_path / "car.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_are_the_2019_cars_pin_map_and_timings():
    car = CarParams()
    assert (car.left_pwm_pin, car.right_pwm_pin) == (12, 13)
    assert (car.left_forward_pin, car.left_backward_pin,
            car.right_forward_pin, car.right_backward_pin) == (6, 22, 23, 24)
    assert (car.left_turn_led_pin, car.right_turn_led_pin, car.error_led_pin,
            car.ready_led_pin, car.active_led_pin) == (4, 9, 5, 16, 26)
    assert (car.start_stop_button_pin, car.shutdown_button_pin) == (21, 14)
    assert car.pwm_frequency_hz == 100.0
    assert (car.camera_width_px, car.camera_height_px) == (80, 60)
    assert car.watchdog_s == 0.5


def test_a_params_file_sets_the_controller_and_the_car(tmp_path):
    path = write(tmp_path, 'preset = "flown2019"\n[steering]\ndesired_range_m = 0.4\n'
                           '[car]\nleft_pwm_pin = 18\nwatchdog_s = 0.3\nshutdown_command = ["sudo", "halt"]\n')
    params, car = load_config(path)
    assert params.steering.desired_range_m == 0.4
    assert params.steering.steer_gain == preset("flown2019").steering.steer_gain
    assert (car.left_pwm_pin, car.right_pwm_pin, car.watchdog_s) == (18, 13, 0.3)
    assert car.shutdown_command == ("sudo", "halt")


def test_a_file_without_car_table_gives_the_defaults_on_the_given_base(tmp_path):
    params, car = load_config(write(tmp_path, "[tracker]\nenabled = false\n"), preset("flown2019"))
    assert car == CarParams()
    assert params.tracker.enabled is False
    assert params.perception == preset("flown2019").perception


@pytest.mark.parametrize("table, field", [
    ("left_pwm_pin = 40", "car.left_pwm_pin"),
    ("left_pwm_pin = true", "car.left_pwm_pin"),
    ("right_pwm_pin = 12", "car.right_pwm_pin"),          # already the left PWM pin
    ("error_led_pin = 21", "car.start_stop_button_pin"),  # the button comes later in the map
    ("pwm_frequency_hz = 0", "car.pwm_frequency_hz"),
    ("watchdog_s = -0.5", "car.watchdog_s"),
    ("watchdog_s = nan", "car.watchdog_s"),
    ("long_press_s = 0", "car.long_press_s"),
    ("camera_width_px = 0", "car.camera_width_px"),
    ("camera_rate_hz = inf", "car.camera_rate_hz"),
    ("shutdown_command = []", "car.shutdown_command"),
    ("shutdown_command = 'poweroff'", "car.shutdown_command"),
    ("shutdown_timeout_s = 0", "car.shutdown_timeout_s"),
    ("shutdown_timeout_s = inf", "car.shutdown_timeout_s"),
    ("turn_led_min_duty_diff = 2", "car.turn_led_min_duty_diff"),
    ("buttons_pull_up = 1", "car.buttons_pull_up"),
    ("wheel_pin = 3", "car.wheel_pin"),
])
def test_a_bad_car_entry_is_refused_naming_the_file_and_the_field(tmp_path, table, field):
    path = write(tmp_path, f"[car]\n{table}\n")
    with pytest.raises(ValueError) as err:
        load_config(path)
    assert str(path) in str(err.value) and field in str(err.value)


def test_unreadable_files_are_refused(tmp_path):
    with pytest.raises(ValueError, match="no such params file"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_config(write(tmp_path, "[car\n"))
    with pytest.raises(ValueError, match="car: expected a table"):
        load_config(write(tmp_path, "car = 3\n"))


def test_car_params_are_frozen_and_validated_on_replace():
    car = CarParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        car.watchdog_s = 1.0
    with pytest.raises(ValueError, match="car.left_forward_pin"):
        dataclasses.replace(car, left_forward_pin=12)


def test_every_car_field_declares_its_bound_or_kind_in_its_metadata():
    for f in dataclasses.fields(CarParams):
        meta = f.metadata
        assert meta["eq"].startswith("Section"), f.name
        assert meta.get("flag") or meta.get("words") or ("bound" in meta and "unit" in meta), f.name
        if f.name.endswith("_pin"):
            assert meta.get("integer") and (meta["bound"].low, meta["bound"].high) == (0, 27)


@pytest.mark.parametrize("table, message", [
    ("watchdog_s = 3600", "car.watchdog_s: must be in (0, 10], got 3600"),
    ("long_press_s = 1e9", "car.long_press_s: must be in (0, 60], got 1000000000.0"),
    ("camera_width_px = 80.0", "car.camera_width_px: expected an integer, got 80.0"),
])
def test_absurd_car_values_are_out_of_their_bounds(tmp_path, table, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        load_config(write(tmp_path, f"[car]\n{table}\n"))


def test_the_devices_take_their_defaults_from_car_params_only():
    """The 2019 car's pins, timings and frame size are stated once, in ``CarParams``."""
    import inspect

    from controller.car.camera import PiCamera, UsbCamera
    from controller.car.drive import L293DDrive
    from controller.car.panel import Panel
    from controller.frame_size import FRAME_HEIGHT_PX, FRAME_WIDTH_PX

    car = CarParams()
    for device in (L293DDrive, Panel):
        defaults = {name: p.default for name, p in inspect.signature(device).parameters.items()
                    if name != "pin_factory"}
        assert defaults == options_for(device, car) and len(defaults) >= 7
    for camera in (PiCamera, UsbCamera):
        parameters = inspect.signature(camera).parameters
        assert (parameters["width_px"].default, parameters["height_px"].default, parameters["rate_hz"].default) == (
            car.camera_width_px, car.camera_height_px, car.camera_rate_hz)
    assert (car.camera_width_px, car.camera_height_px) == (FRAME_WIDTH_PX, FRAME_HEIGHT_PX) == (80, 60)
