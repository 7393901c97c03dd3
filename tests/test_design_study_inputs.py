"""Bad input to the design studies' parts: lens files, the twin's lens and leader settings, ``twin lens-fit``,
frames into ``controller.marker`` and ``HeadingFollower``: each is one ``ValueError`` line (CLI: exit 2)."""
import math

import numpy as np
import pytest

from cli import main
from controller.heading_follower import HeadingFollower
from controller.lens import LENSES, Lens, get_lens
from controller.marker import detect_marker
from controller.params import preset
from controller.safety_layer import STOP_CONTROLLER_ERROR, SafeController
from controller.steering import STOP_NOT_FINITE
from twin.sim.camera_config import CameraConfig

GOOD = 'model = "fisheye"\nfocal_per_width = 0.45\n'


@pytest.mark.parametrize("body,message", [
    ('[lens]\nmodel = "fisheye"\n', "lens: needs model and focal_per_width"),
    ('[lens]\nmodel = "fisheye"\nfocal_per_width = "abc"\n', "lens.focal_per_width: expected a number, got 'abc'"),
    ('[lens]\nmodel = "fisheye"\nfocal_per_width = true\n', "lens.focal_per_width: expected a number"),
    ('[lens]\nmodel = "fisheye"\nfocal_per_width = nan\n', "lens focal_per_width: must be in [0.01, 100], got nan"),
    (f"[lens]\n{GOOD}center_frac = 5\n", "lens.center_frac: expected a list of 2 numbers, got 5"),
    (f'[lens]\n{GOOD}k = "abcd"\n', "lens.k: expected a list of 4 numbers"),
    (f'[lens]\n{GOOD}k = [0.1, "x", 0, 0]\n', "lens.k: expected a number, got 'x'"),
    (f"[lens]\n{GOOD}k = [50.0, 0, 0, 0]\n", "lens k: need four coefficients within +-10"),
    (f"[lens]\n{GOOD}source = [1, 2]\n", "lens.source: expected a string"),
    ("[lens]\nmodel = 3\nfocal_per_width = 0.45\n", "lens.model: expected a string, got 3"),
    ("lens = 5\n", "no [lens] table"),
    ("[lenz]\n", "no [lens] table"),
    # k1 = -1 at f = 0.3 W: theta (1 - theta^2) peaks at 2 / 3^1.5 = 0.385 at theta = 1 / sqrt(3), the image's
    # edge is at 0.5 / 0.3 = 1.67: no ray for most pixels
    ('[lens]\nmodel = "fisheye"\nfocal_per_width = 0.3\nk = [-1.0, 0, 0, 0]\n', "stops growing at r / f = 0.385"),
])
def test_a_broken_lens_file_is_one_line_naming_file_and_field(tmp_path, body, message):
    path = tmp_path / "broken.toml"
    path.write_text(body)
    with pytest.raises(ValueError) as caught:
        get_lens(str(path))
    assert str(caught.value).startswith(f"{path}: ") and message in str(caught.value)
    assert len(str(caught.value).splitlines()) == 1


def test_a_folder_and_a_huge_file_are_no_lens_files(tmp_path):
    (tmp_path / "dir.toml").mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        get_lens(str(tmp_path / "dir.toml"))
    huge = tmp_path / "huge.toml"
    with open(huge, "wb") as out:
        out.truncate(2 * 1024 * 1024)
    with pytest.raises(ValueError, match="too large for a lens file"):
        get_lens(str(huge))


def test_a_lens_must_reach_the_frame_s_corners():
    """Equidistant with k1 = -0.1: theta_d' = 1 - 0.3 theta^2 vanishes at theta = 1.826, theta_d = 1.217 there. At
    f = 0.45 W the edge of the width (1.11) is within reach, a 4:3 frame's corners (0.625 / 0.45 = 1.39) are not."""
    lens = Lens("fisheye", 0.45, k=(-0.1, 0.0, 0.0, 0.0))
    assert lens.max_theta_d() == pytest.approx(math.sqrt(1 / 0.3) * (1 - 0.1 / 0.3), rel=1e-4)
    lens.check_frame(80, 20)  # a wide strip: corners at hypot(40, 10) / 36 = 1.15
    with pytest.raises(ValueError, match="inside a 80x60 frame"):
        lens.check_frame(80, 60)
    assert Lens("fisheye", 0.45).max_theta_d() == pytest.approx(math.pi)  # the equidistant lens never turns
    for preset_lens in LENSES.values():
        for width, height in ((80, 60), (160, 120), (320, 240)):
            preset_lens.check_frame(width, height)


def test_the_camera_refuses_a_lens_that_cannot_fill_its_frame(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(f"[lens]\n{GOOD}k = [-0.1, 0, 0, 0]\n")
    CameraConfig(lens=str(path), height_px=20)
    with pytest.raises(ValueError, match=r"^camera.lens: lens k: .* 80x60 frame"):
        CameraConfig(lens=str(path))


@pytest.mark.parametrize("argv,message", [
    (["--set", "camera.lens=BROKEN"], "camera.lens: BROKEN: lens.center_frac: expected a list of 2 numbers"),
    (["--set", "params.perception.lens=BROKEN"], "perception.lens: BROKEN: lens.center_frac"),
    (["--set", "camera.lens=fisheye99"], "camera.lens: lens 'fisheye99': expected one of"),
    (["--set", "leader.drive=bogus"], "leader.drive: must be one of ['toy', 'proportional'], got 'bogus'"),
    (["--set", 'leader.marker="yes"'], "leader.marker: expected true or false, got 'yes'"),
    (["--physics", "bogus"], "physics: must be one of ['default', 'fast'], got 'bogus'"),
    (["--set", "camera.pair_lag_s=abc"], "camera.pair_lag_s: expected a number, got 'abc'"),
    (["--set", "camera.latency_s=abc"], "camera.latency_s: expected a number, got 'abc'"),
    (["--set", "camera.width_px=abc"], "camera.width_px: expected an integer, got 'abc'"),
    (["--set", "exposure.max_gain=abc"], "exposure.max_gain: expected a number, got 'abc'"),
])
def test_twin_run_with_a_bad_lens_leader_or_physics_is_one_line_exit_2(tmp_path, capsys, argv, message):
    broken = tmp_path / "broken.toml"
    broken.write_text(f"[lens]\n{GOOD}center_frac = 5\n")
    argv = [a.replace("BROKEN", str(broken)) for a in argv]
    message = message.replace("BROKEN", str(broken))
    assert main(["run", "left-turn", "--duration", "0.2", "--out", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("twin: ") and message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv,message", [
    (["FILE"], "FILE: not a folder"),
    (["MISSING"], "MISSING: no such folder"),
    (["DIR", "--board", "0x5"], "--board '0x5': expected inner corners as COLSxROWS"),
    (["DIR", "--board", "abc"], "--board 'abc'"),
    (["DIR", "--square-m", "0"], "--square-m 0.0: expected the side of a square in metres"),
    (["DIR", "--square-m", "-1"], "--square-m -1.0"),
    (["DIR", "--square-m", "nan"], "--square-m nan"),
    (["DIR", "--out", "NOWHERE/lens.toml"], "no such folder"),
])
def test_twin_lens_fit_bad_arguments_are_one_line_exit_2(tmp_path, capsys, argv, message):
    (tmp_path / "photo.png").write_bytes(b"")
    names = {"FILE": str(tmp_path / "photo.png"), "MISSING": str(tmp_path / "none"), "DIR": str(tmp_path),
             "NOWHERE": str(tmp_path / "nowhere")}
    for name, value in names.items():
        argv = [a.replace(name, value) for a in argv]
        message = message.replace(name, value)
    assert main(["lens-fit", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("frame", [None, [[0, 0], [0, 0]], np.zeros((0, 0, 3), np.uint8), np.zeros((0, 5), np.uint8),
                                   np.zeros((60, 80, 4), np.uint8), np.zeros((60, 80, 3)), np.zeros(10, np.uint8)])
def test_a_frame_of_the_wrong_shape_or_type_is_a_value_error(frame):
    with pytest.raises(ValueError, match="frame"):
        detect_marker(frame, LENSES["pinhole50"])
    with pytest.raises(ValueError, match="frame"):
        HeadingFollower(preset("paper")).step(frame, 0.0)


def test_a_nan_in_the_heading_filter_is_a_safe_stop():
    """The filter poisoned mid-run: the safety layer stops both motors for good, with its reason and one line."""
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[28:32, 38:42] = (255, 255, 0)
    follower = HeadingFollower(preset("paper"))
    lines = []
    safe = SafeController(follower, follower.params, name="heading", on_fault=lines.append)
    first = safe.step(frame, 0.0)
    assert first.duty_left > 0.0 and first.record.stop_reason == ""
    follower.tracker.ukf.x[:] = math.nan
    for t_s in (0.1, 0.2):
        command = safe.step(frame, t_s)
        assert (command.duty_left, command.duty_right) == (0.0, 0.0)
        assert command.record.stop_reason in (STOP_CONTROLLER_ERROR, STOP_NOT_FINITE)
    assert len(lines) == 1 and "t_s=0.100" in lines[0]


def test_a_frame_too_large_to_render_is_refused():
    """20000x15000 through a lens would need 4.5 GB for its rays alone: refused before anything is drawn."""
    CameraConfig(lens="fisheye120", width_px=4096, height_px=3072)
    for width_px, supersample in ((20000, 1), (2100, 2)):
        with pytest.raises(ValueError, match="at most 4096 px each, supersample included"):
            CameraConfig(lens="fisheye120", width_px=width_px, height_px=1500, supersample=supersample)
