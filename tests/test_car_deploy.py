"""deploy/: the systemd unit, the example params file and the install script for the Pi."""
import configparser
import re
import shlex
import shutil
import subprocess
import sys

import pytest

from cli.car import build_parser
from controller.car.config import CarParams, load_config
from controller.params import preset
from tests.conftest import REPO

DEPLOY = REPO / "deploy"


@pytest.fixture(scope="module")
def unit():
    parser = configparser.ConfigParser(interpolation=None, strict=False)
    parser.optionxform = str
    parser.read(DEPLOY / "follower-car.service")
    return parser


def test_the_service_runs_as_a_dedicated_user_in_the_gpio_and_video_groups(unit):
    service = unit["Service"]
    assert service["User"] == "follower"
    assert set(service["SupplementaryGroups"].split()) == {"gpio", "video"}
    assert service["Restart"] == "on-failure"
    assert unit["Install"]["WantedBy"] == "multi-user.target"


def test_the_service_has_no_network_and_listens_on_nothing(unit):
    service = unit["Service"]
    assert service["IPAddressDeny"] == "any"
    families = service["RestrictAddressFamilies"].split()
    assert "AF_INET" not in families and "AF_INET6" not in families
    assert not any(key.startswith("Listen") for key in service)
    assert "Socket" not in unit


def test_the_service_command_line_is_one_follower_car_accepts(unit):
    words = shlex.split(unit["Service"]["ExecStart"].replace("%%", "%"))
    assert words[0].endswith("/follower-car")
    args = build_parser().parse_args(words[1:])
    assert args.command == "run" and args.wait and args.save_frames and not args.dry_run
    assert args.source == "picamera2" and args.params == "/etc/follower-car/params.toml"
    assert args.log.endswith("%Y%m%d-%H%M%S")  # a new run folder per drive


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_systemd_accepts_the_unit(tmp_path):
    unit_path = tmp_path / "follower-car.service"
    shutil.copy(DEPLOY / "follower-car.service", unit_path)
    out = subprocess.run(["systemd-analyze", "verify", str(unit_path)], capture_output=True, text=True)
    complaints = [line for line in (out.stdout + out.stderr).splitlines()
                  if line.strip() and "is not executable" not in line]  # the venv exists only on the Pi
    assert complaints == []


def test_the_installed_params_file_is_the_defaults():
    params, car = load_config(DEPLOY / "params.toml")
    assert car == CarParams()
    assert params == preset("flown2019")


def test_the_install_script_takes_the_heavy_packages_from_apt_and_never_mujoco():
    script = (DEPLOY / "install.sh").read_text()
    assert subprocess.run(["bash", "-n", str(DEPLOY / "install.sh")]).returncode == 0
    apt = re.search(r"apt-get install[^\n]*(\n\s+[^\n]*)*", script).group(0)
    for package in ("python3-numpy", "python3-scipy", "python3-opencv", "python3-picamera2",
                    "python3-gpiozero", "python3-lgpio"):
        assert package in apt
    pip_lines = [line for line in script.splitlines() if "pip\" install" in line]
    assert pip_lines and all("--no-deps" in line for line in pip_lines)
    assert any('-r "$REPO/deploy/requirements-car.txt"' in line for line in pip_lines)
    pins = [line.split(";")[0].strip() for line in (DEPLOY / "requirements-car.txt").read_text().splitlines()]
    assert pins and all(re.fullmatch(r"[\w.-]+==[\w.]+", pin) for pin in pins), pins  # exact versions only
    assert "--system-site-packages" in script
    assert "follower-car.rules" in script and "params.toml" in script


def test_the_polkit_rule_allows_only_poweroff_for_the_service_user():
    rule = (DEPLOY / "follower-car.rules").read_text()
    assert 'subject.user == "follower"' in rule
    assert set(re.findall(r'"(org\.freedesktop\.[\w.-]+)"', rule)) == {
        "org.freedesktop.login1.power-off", "org.freedesktop.login1.power-off-multiple-sessions",
        "org.freedesktop.login1.power-off-ignore-inhibit"}
    assert tuple(CarParams().shutdown_command) == ("systemctl", "poweroff")


def _exposure(unit_path) -> float:
    out = subprocess.run(["systemd-analyze", "security", "--offline=yes", str(unit_path)],
                         capture_output=True, text=True)
    match = re.search(r"Overall exposure level for \S+: ([\d.]+)", out.stdout + out.stderr)
    assert match, out.stdout + out.stderr
    return float(match.group(1))


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_the_sandbox_scores_at_most_3_5(tmp_path):
    unit_path = tmp_path / "follower-car.service"
    shutil.copy(DEPLOY / "follower-car.service", unit_path)
    assert _exposure(unit_path) <= 3.5


def test_the_sandbox_keeps_the_devices_the_camera_and_motors_need(unit):
    service = unit["Service"]
    assert service["DevicePolicy"] == "closed"
    lines = (DEPLOY / "follower-car.service").read_text().splitlines()
    allowed = dict(line.split("=", 1)[1].split() for line in lines if line.startswith("DeviceAllow="))
    assert allowed == {"char-gpiochip": "rw", "char-video4linux": "rw", "char-media": "rw", "char-dma_heap": "rw"}
    assert service["UMask"] == "0027"
    assert service["CapabilityBoundingSet"] == ""


MDWE_CHECK = """
import ctypes, sys
libc = ctypes.CDLL(None, use_errno=True)
if libc.prctl(65, 1, 0, 0, 0) != 0:  # PR_SET_MDWE, what MemoryDenyWriteExecute= sets
    sys.exit(77)
import numpy as np, cv2
from controller.follower import Follower
frame = np.zeros((60, 80, 3), np.uint8); frame[28:32, 38:42] = (255, 255, 0)
cmd = Follower().step(cv2.GaussianBlur(frame, (3, 3), 0), 0.0)
print(cmd.record.visible, float(np.linalg.inv(np.eye(4) * 2)[0, 0]))
"""


def test_numpy_opencv_and_the_controller_run_under_memory_deny_write_execute():
    out = subprocess.run([sys.executable, "-c", MDWE_CHECK], cwd=REPO, capture_output=True, text=True)
    if out.returncode == 77:
        pytest.skip("this kernel has no PR_SET_MDWE")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "0.5"]
