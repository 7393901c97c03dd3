"""Shared fixtures: where the recorded 2019 runs are; the ``--regenerate-golden`` option."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from twin.sim.gl import choose_backend

choose_backend()  # before any test module imports MuJoCo
os.environ["XDG_DATA_HOME"] = tempfile.mkdtemp(prefix="follower-twin-tests-")  # no user's scenarios in the tests

REPO = Path(__file__).resolve().parents[1]


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--regenerate-golden", action="store_true", dest="regenerate_golden",
                     help="rewrite tests/data/golden/ from this code (after a deliberate change of "
                          "physics or rendering; see tests/test_golden_telemetry.py)")


def real_runs_dir() -> Path:
    """The recorded runs: ``$FOLLOWER_SHARED/data/real_runs`` when set, else the copy in the repository."""
    shared = os.environ.get("FOLLOWER_SHARED")
    return Path(shared) / "data" / "real_runs" if shared else REPO / "data" / "real_runs"


@pytest.fixture(scope="session")
def real_runs() -> Path:
    path = real_runs_dir()
    if not (path / "leftTurnKalman" / "frames.npz").is_file():
        pytest.fail(f"the recorded runs are missing: expected {path}")
    return path
