"""cli/: the `twin` command on top of the packages: `--help` and `list` load no physics, a broken
OpenGL backend is one line, every package's commands are there."""
import os
import subprocess
import sys

import pytest

from tests.conftest import REPO

HEAVY = ("mujoco", "dm_control", "cv2", "matplotlib", "scipy", "calibration.fit.calibrate",
         "twin.sim.physics", "twin.sim.world")
"""What `twin --help` and `twin list` must not import: MuJoCo, dm_control and the slow libraries."""

CHECK = """
import sys
from cli import main
try:
    main(["--help"])
except SystemExit as stop:
    assert stop.code == 0, stop.code
for command in sys.argv[1:]:
    try:
        main([command, "--help"])
    except SystemExit as stop:
        assert stop.code == 0, stop.code
assert main(["list"]) == 0
heavy = %r
print("LOADED", sorted(m for m in sys.modules if any(m == h or m.startswith(h + ".") for h in heavy)))
"""


def _python(code: str, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], cwd=REPO, capture_output=True, text=True,
                          timeout=120, env=env or dict(os.environ))


def test_help_and_list_import_no_mujoco_nor_calibration_fits():
    out = _python(CHECK % (HEAVY,), "run", "drive", "calibrate")
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1] == "LOADED []", out.stdout
    assert "motion-fit" in out.stdout and "circle" in out.stdout  # the commands and the scenarios are there


@pytest.mark.parametrize("backend", ["bogus", "glfw-typo"])
def test_a_bad_mujoco_gl_does_not_break_help_and_is_one_line_for_a_run(tmp_path, backend):
    env = dict(os.environ, MUJOCO_GL=backend)
    out = _python(CHECK % (HEAVY,), env=env)
    assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
    for argv in (["run", "straight", "--duration", "1", "--out", str(tmp_path)],
                 ["drive", "--duty-left", "1", "--duty-right", "1"]):
        run = subprocess.run([sys.executable, "-m", "cli", *argv], cwd=REPO, capture_output=True, text=True,
                             timeout=120, env=env)
        assert run.returncode == 2, run.stderr
        assert (run.stderr.startswith("twin: MuJoCo cannot load its OpenGL backend")
                and len(run.stderr.splitlines()) == 1)
    assert not any(tmp_path.iterdir())


def test_every_command_module_adds_its_commands():
    from cli import COMMAND_MODULES, parser

    commands = parser()._subparsers._group_actions[0].choices
    assert {"run", "render", "report", "list", "drive", "calibrate", "camera-fit", "motion-fit"} <= set(commands)
    assert COMMAND_MODULES[0] == "cli.run"


def test_no_package_imports_the_command_layer_or_upward():
    """The floors: twin never imports calibration, no package imports cli (even inside a function)."""
    import ast

    upward = {"controller": {"twin", "calibration", "cli", "mujoco", "dm_control"},
              "twin": {"calibration", "cli"}, "calibration": {"cli"}}
    found = []
    for package, banned in upward.items():
        for path in (REPO / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                found += [f"{path.relative_to(REPO)}: {n}" for n in names if n.split(".")[0] in banned]
    assert found == []


ROOMS = {"twin.sim": 0, "twin.scenario": 1, "twin": 2, "twin.viz": 3, "twin.sweep": 4,
         "calibration.runs": 0, "calibration.overhead": 1, "calibration.fit": 2, "calibration": 3}
"""The floors inside twin/ and calibration/: sim at the bottom, scenario on it, run.py (and the run's summary
and outcomes, twin/ top level) on both, the views and the sweeps on the run; the overhead video on the analysis
of recorded runs, the fits on both (a run's video track is a measurement). A room imports only rooms below it
(none of its own floor)."""


def _room(module: str) -> str:
    """The room of a dotted module name: its subpackage, or the package for a top-level module."""
    parts = module.split(".")
    return ".".join(parts[:2]) if ".".join(parts[:2]) in ROOMS else parts[0]


def test_the_rooms_of_twin_and_calibration_import_only_downward():
    """No arrow up between the subpackages, and no two subpackages of one floor importing each other."""
    import ast

    found = []
    for package in ("twin", "calibration"):
        for path in (REPO / package).rglob("*.py"):
            here = _room(".".join(path.relative_to(REPO).with_suffix("").parts))
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
                for name in names:
                    there = _room(name)
                    if there.split(".")[0] == package and there != here and ROOMS[there] >= ROOMS[here]:
                        found.append(f"{path.relative_to(REPO)}: {name}")
    assert found == []
    assert _room("twin.sim.physics") == _room("twin.sim") == "twin.sim" and _room("twin.run") == "twin"


def test_run_help_states_the_cameras_own_defaults(capsys):
    from cli import main
    from twin.sim.camera_config import CameraConfig

    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    camera = CameraConfig()
    assert f"5-15 Hz on the car (default {camera.rate_hz:g})" in text
    assert f"std of the frame interval, s (default {camera.jitter_s:g})" in text
    assert f"capture-to-command latency, s (default {camera.latency_s:g})" in text
