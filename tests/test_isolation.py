"""The controller runs on the Pi: importing any of it must not pull in MuJoCo or dm_control."""
import subprocess
import sys

from tests.conftest import REPO

CHECK = """
import pkgutil, importlib, sys, controller
for m in pkgutil.walk_packages(controller.__path__, 'controller.'):
    importlib.import_module(m.name)
bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control'))
print(bad)
sys.exit(1 if bad else 0)
"""


def test_controller_never_imports_mujoco():
    out = subprocess.run([sys.executable, "-c", CHECK], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_recorded_runs_ship_in_the_repository():
    """A bare clone has no ../shared: every file the tests read of the 2019 runs is tracked in git."""
    tracked = subprocess.run(["git", "ls-files", "data/real_runs"], cwd=REPO, capture_output=True,
                             text=True, check=True).stdout.split()
    for run in ("leftTurnKalman", "sporadicObscurationNoKalman"):
        for name in ("telemetry.csv", "frames.npz"):
            assert f"data/real_runs/{run}/{name}" in tracked
    assert not any(name.endswith(".mp4") for name in tracked), "the overhead videos are a reference, not test data"
