"""twin/sim/command_params.py: one reading of --params gives the controller, the car and the twin their tables."""
import dataclasses
import json

import pytest

import controller.tomlfile
from cli import main
from twin.sim.chassis_params import model_chassis
from twin.sim.command_params import command_params


@pytest.fixture
def reads(monkeypatch):
    """The paths read as TOML text, in order."""
    seen = []
    read = controller.tomlfile.read_text_file

    def counting(path, *args, **kwargs):
        seen.append(path)
        return read(path, *args, **kwargs)

    monkeypatch.setattr(controller.tomlfile, "read_text_file", counting)
    return seen


def test_one_reading_gives_each_owner_its_table(tmp_path, reads):
    path = tmp_path / "car.toml"
    path.write_text("[steering]\ndesired_range_m = 0.4\n[car]\nwatchdog_s = 0.3\n[twin]\ntyre_friction = 0.8\n")
    choice, physics = command_params(path, "flown2019")
    assert reads == [path]
    assert choice.params.steering.desired_range_m == 0.4 and choice.params.steering.steer_gain == 7.0  # flown2019's
    assert physics == dataclasses.replace(model_chassis(), tyre_friction=0.8)
    assert (choice.preset_name, choice.source) == ("flown2019", f"{path} (--params) on preset flown2019 (--preset)")


def test_each_owner_names_the_file_and_its_table(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[twin]\ntyre_friction = 0.0\n")
    with pytest.raises(ValueError, match=r"^.*mine\.toml: twin\.tyre_friction: must be in \(0, 10\], got 0\.0$"):
        command_params(path, "paper")
    path.write_text("[car]\nleft_pwm_pin = 99\n")
    with pytest.raises(ValueError, match=r"mine\.toml: car\.left_pwm_pin: must be in \[0, 27\], got 99"):
        command_params(path, "paper")
    path.write_text("[twinn]\ntyre_friction = 0.8\n")  # a table nobody owns is a typo
    with pytest.raises(ValueError, match=r"mine\.toml: twinn: unknown section"):
        command_params(path, "paper")


def test_twin_run_records_the_preset_its_params_started_from(tmp_path):
    path = tmp_path / "lined.toml"
    path.write_text('preset = "paper"\n[steering]\ndesired_range_m = 0.5\n')
    out = tmp_path / "run"
    assert main(["run", "straight", "--duration", "1", "--preset", "flown2019", "--params", str(path),
                 "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    # the file's own preset line wins over --preset, and the summary says which one was used
    assert (summary["preset"], summary["desired_range_m"]) == ("paper", 0.5)
    assert "preset paper + " in (out / "params.toml").read_text().splitlines()[0]
