"""controller/tomlfile.py: every broken params file gives one short line naming the file, never a hang."""
import os
import threading

import pytest

from controller.car.config import load_config
from controller.params import load_params, preset
from controller.tomlfile import BRIEF_CHARS, brief


def _refused(path, *loaders) -> str:
    messages = set()
    for load in loaders or (load_params, load_config):
        with pytest.raises(ValueError) as err:
            load(path)
        messages.add(str(err.value))
    (message,) = messages
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message


def test_an_integer_beyond_a_float_is_out_of_bounds_not_an_overflow(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(f"[steering]\nsteer_gain = {10 ** 400}\n")
    message = _refused(path)
    assert "steering.steer_gain: must be in [0, 1000], got an integer of 1329 bits" in message
    path.write_text(f"[car]\nwatchdog_s = {2 ** 1100}\n")
    assert "car.watchdog_s: must be in (0, 10], got an integer of 1101 bits" in _refused(path, load_config)


def test_nesting_2000_deep_is_one_line(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 2000 + "]" * 2000 + "\n")
    assert _refused(path) == f"{path}: not valid TOML: nested too deeply"


def test_a_5000_digit_integer_names_the_file(tmp_path):
    path = tmp_path / "digits.toml"
    path.write_text("[steering]\nsteer_gain = " + "7" * 5000 + "\n")
    message = _refused(path)
    assert message.startswith(f"{path}: not valid TOML:") and len(message) < 500


def test_a_fifo_is_refused_at_once(tmp_path):
    path = tmp_path / "fifo.toml"
    os.mkfifo(path)
    done = []
    worker = threading.Thread(target=lambda: done.append(_refused(path)), daemon=True)
    worker.start()
    worker.join(5.0)
    if not done:  # unblock the reader so that the test run goes on, then fail
        with open(path, "w"):
            pass
        pytest.fail("reading a FIFO blocked")
    assert done[0] == f"{path}: not a regular file, expected a TOML file"


def test_a_directory_is_named(tmp_path):
    assert _refused(tmp_path) == f"{tmp_path}: is a directory, expected a TOML file"


def test_a_huge_value_gives_a_short_message(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text('[perception]\ncolor = "' + "r" * 500_000 + '"\n')
    message = _refused(path)
    assert message.startswith(f"{path}: perception.color: must be one of ['yellow', 'green'], got 'rrr")
    assert len(message) < len(str(path)) + 200
    path.write_text("[car]\nshutdown_command = [" + ", ".join(['"x"'] * 100 + ['""']) + "]\n")
    assert len(_refused(path, load_config)) < len(str(path)) + 200
    assert len(brief("x" * 10 ** 6)) < BRIEF_CHARS + 20


def test_a_file_above_1_mib_is_refused_unread(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("# " + "x" * (1 << 20) + "\n")
    assert "too large for a params file" in _refused(path)


def test_a_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + 'preset = "flown2019"\n[steering]\ndesired_range_m = 0.35\n'.encode())
    params = load_params(path)
    assert params.steering.desired_range_m == 0.35 and params.perception == preset("flown2019").perception


def test_not_utf8_is_named(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes("# caf\xe9\n".encode("latin-1"))
    assert "not UTF-8 text" in _refused(path)


def test_the_car_reads_its_own_table_and_the_controller_leaves_it(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text("[car]\nleft_pwm_pin = 40\n")
    assert "car.left_pwm_pin: must be in [0, 27], got 40" in _refused(path, load_config)
    assert load_params(path) == preset("paper")  # the [car] table is the car's to check, not the controller's


def test_every_command_refuses_a_bad_car_table_as_follower_car_does(real_runs, tmp_path, capfd, caplog):
    from cli import main as twin_main
    from cli.car import main as car_main
    from cli.replay import main as replay_main
    path = tmp_path / "car.toml"
    path.write_text("[car]\nwatchdog_s = -1\n")
    assert twin_main(["run", "straight", "--params", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert car_main(["run", "--params", str(path), "--dry-run", "--source", str(tmp_path)]) == 2
    line = f"{path}: car.watchdog_s: must be in (0, 10], got -1"
    assert capfd.readouterr().err == f"twin: {line}\n"
    assert caplog.messages == [f"follower-car: {line}"]
    assert not (tmp_path / "out" / "telemetry.csv").exists()
    assert replay_main([str(real_runs / "leftTurnKalman"), "--from-log", "--params", str(path)]) == 2
    assert capfd.readouterr().err == f"replay: {line}\n"


def test_reading_a_params_file_does_not_load_the_car(tmp_path):
    """The controller's params reader stays below the car's package (which builds on it)."""
    import subprocess
    import sys
    path = tmp_path / "p.toml"
    path.write_text('preset = "flown2019"\n[car]\nwatchdog_s = 0.3\n[twin]\ntyre_friction = 0.8\n')
    code = ("import sys; from controller.params import load_params; "
            f"p = load_params({str(path)!r}); "
            "assert p.steering.steer_gain == 7.0; "
            "print(sorted(m for m in sys.modules if m.startswith('controller.car')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
