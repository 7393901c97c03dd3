"""cli/car.py and controller/car/launch.py:
the follower-car command, dry runs against controller.replay, signals, crashes."""
import logging
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cli.car import main
from cli.replay import main as replay_main
from controller.car.launch import shutdown_action
from controller.params import preset
from controller.replay import replay
from controller.runlog import load_run
from controller.telemetry import COLUMNS, read_telemetry
from tests.conftest import REPO


@pytest.fixture
def logs(caplog):
    caplog.set_level(logging.INFO, logger="controller.car")
    return caplog


def test_dry_run_writes_the_telemetry_controller_replay_computes(real_runs, tmp_path, logs):
    source = real_runs / "leftTurnKalman"
    out = tmp_path / "dry"
    assert main(["run", "--dry-run", "--source", str(source), "--preset", "flown2019",
                 "--log", str(out), "--save-frames"]) == 0
    ours = read_telemetry(out / "telemetry.csv")
    assert tuple(ours) == COLUMNS  # exactly the twin's format
    run = load_run(source)
    expected = replay(run, preset("flown2019")).replayed
    assert len(ours["t_s"]) == run.n_frames == 91
    assert np.array_equal(ours["t_s"], run.log["t_s"])           # the recorded timestamps
    assert np.abs(ours["duty_left"] - expected["duty_left"]).max() == 0.0
    assert np.abs(ours["duty_right"] - expected["duty_right"]).max() == 0.0
    for column in COLUMNS:
        assert np.array_equal(ours[column], expected[column]), column
    # The dry run's own folder replays: follower-replay DIR.
    assert np.array_equal(load_run(out).camera, run.camera)
    assert replay_main([str(out)]) == 0
    assert "all 91 frames played" in logs.text


def test_dry_run_without_the_filter_matches_replay_without_it(real_runs, tmp_path):
    source = real_runs / "sporadicObscurationNoKalman"
    out = tmp_path / "dry"
    assert main(["run", "--dry-run", "--no-kalman", "--source", str(source), "--log", str(out)]) == 0
    ours = read_telemetry(out / "telemetry.csv")
    expected = replay(load_run(source), preset("flown2019"), kalman=False).replayed
    assert np.array_equal(ours["duty_left"], expected["duty_left"])
    assert np.array_equal(ours["duty_right"], expected["duty_right"])
    assert (ours["duty_left"] == 0).any()  # it stops whenever the ball is hidden
    assert not (out / "frames.npz").exists()


def test_a_params_file_with_a_car_table_is_used(real_runs, tmp_path):
    params = tmp_path / "car.toml"
    params.write_text('preset = "flown2019"\n[car]\nleft_pwm_pin = 18\nright_pwm_pin = 19\n')
    out = tmp_path / "dry"
    assert main(["run", "--dry-run", "--params", str(params), "--source", str(real_runs / "leftTurnKalman"),
                 "--log", str(out)]) == 0
    assert len(read_telemetry(out / "telemetry.csv")["t_s"]) == 91


def test_a_params_file_without_a_preset_line_is_on_top_of_preset(real_runs, tmp_path):
    """--params means what it means on every command: on top of the file's preset line, else of --preset."""
    import dataclasses

    from controller.params import load_params

    params = tmp_path / "car.toml"
    params.write_text("[steering]\ndesired_range_m = 0.35\n[car]\nwatchdog_s = 0.4\n")
    for preset_options, name in (([], "flown2019"), (["--preset", "paper"], "paper")):
        out = tmp_path / name
        assert main(["run", "--dry-run", "--params", str(params), *preset_options,
                     "--source", str(real_runs / "leftTurnKalman"), "--log", str(out)]) == 0
        base = preset(name)
        expected = dataclasses.replace(base, steering=dataclasses.replace(base.steering, desired_range_m=0.35))
        assert load_params(out / "params.toml") == expected  # the params the drive ran with


@pytest.mark.parametrize("argv, message", [
    (["--source", "{runs}/leftTurnKalman"], "only played with --dry-run"),
    (["--dry-run", "--source", "{runs}/leftTurnKalman", "--save-frames"], "--save-frames needs --log"),
    (["--dry-run", "--source", "{runs}/nowhere"], "nowhere: no such run folder"),
    (["--dry-run", "--params", "{tmp}/bad.toml", "--source", "{runs}/leftTurnKalman"], "car.watchdog_s"),
    (["--dry-run", "--preset", "fast", "--source", "{runs}/leftTurnKalman"], "unknown preset"),
    (["--source", "usb:0"], "python3-lgpio"),  # a real run on a PC: says what to install
])
def test_bad_command_lines_exit_2_saying_why(real_runs, tmp_path, logs, argv, message):
    (tmp_path / "bad.toml").write_text("[car]\nwatchdog_s = 0\n")
    argv = [a.format(runs=real_runs, tmp=tmp_path) for a in argv]
    assert main(["run", *argv]) == 2
    assert message in logs.text


def test_the_shutdown_command_is_printed_in_a_dry_run_and_run_otherwise(tmp_path, capsys):
    marker = tmp_path / "ran"
    command = ("sh", "-c", f"echo down > {marker}")
    shutdown_action(command, dry_run=True, timeout_s=5.0)()
    assert "dry run: would run sh -c" in capsys.readouterr().out and not marker.exists()
    shutdown_action(command, dry_run=False, timeout_s=5.0)()
    assert marker.read_text() == "down\n"


def test_a_shutdown_command_that_hangs_is_killed_after_its_timeout(logs):
    start = time.monotonic()
    shutdown_action(("sleep", "30"), dry_run=False, timeout_s=0.3)()
    assert time.monotonic() - start < 10  # killed, not waited for
    assert "did not end within 0.3 s" in logs.text


def test_a_shutdown_command_that_cannot_start_is_logged(logs):
    shutdown_action(("/nonexistent/poweroff",), dry_run=False, timeout_s=1.0)()
    assert "cannot run /nonexistent/poweroff" in logs.text


def start_dry_run(source, out):
    """The CLI in its own process, playing ``source`` at its recorded pace, once 10 rows are on disk."""
    proc = subprocess.Popen([sys.executable, "-m", "cli.car", "run", "--dry-run", "--source", str(source),
                             "--pace", "recorded", "--log", str(out), "--save-frames"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        csv = out / "telemetry.csv"
        if csv.exists() and csv.read_text().count("\n") > 10:
            return proc
        time.sleep(0.05)
    proc.kill()
    pytest.fail(f"no telemetry from the dry run: {proc.communicate()}")


def assert_replayable(out):
    run = load_run(out)
    assert 10 <= run.n_frames < 91 and run.camera is not None
    replayed = replay(run, preset("flown2019")).replayed
    assert np.array_equal(replayed["duty_left"], run.log["duty_left"])
    assert np.array_equal(replayed["duty_right"], run.log["duty_right"])


def test_sigterm_ends_a_dry_run_cleanly_with_its_frames_saved(real_runs, tmp_path):
    out = tmp_path / "dry"
    proc = start_dry_run(real_runs / "leftTurnKalman", out)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=20)
    assert proc.returncode == 0, stderr
    assert "safe stop: SIGTERM received; motors off" in stderr
    assert not (out / "frames.u8").exists()
    assert_replayable(out)


def test_after_sigkill_recover_rebuilds_the_frames(real_runs, tmp_path):
    out = tmp_path / "dry"
    proc = start_dry_run(real_runs / "leftTurnKalman", out)
    proc.kill()
    proc.communicate(timeout=20)
    assert (out / "frames.u8").exists() and not (out / "frames.npz").exists()
    assert main(["recover", str(out)]) == 0
    assert_replayable(out)


BLOCK_PI_LIBRARIES = """
import sys
for name in ("picamera2", "libcamera", "gpiozero", "lgpio", "cv2"):
    sys.modules[name] = None
import importlib, pkgutil, controller.car
for m in pkgutil.walk_packages(controller.car.__path__, "controller.car."):
    importlib.import_module(m.name)
from controller.car.deps import MissingDependency
from controller.car.drive import L293DDrive
from controller.car.camera import PiCamera
for build in (L293DDrive, PiCamera):
    try:
        build()
    except MissingDependency as err:
        print(err)
"""


def test_the_package_imports_without_the_pi_libraries_and_names_them_when_needed():
    out = subprocess.run([sys.executable, "-c", BLOCK_PI_LIBRARIES], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "sudo apt install python3-gpiozero" in out.stdout
    assert "sudo apt install python3-picamera2" in out.stdout
