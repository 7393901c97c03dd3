"""The lock: ``make run``/``make test`` install exactly uv.lock, and the car installs its locked filterpy."""
from __future__ import annotations

import os
import tomllib
from importlib.metadata import version
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
LOCKED = ("mujoco", "dm-control", "filterpy", "numpy", "scipy", "opencv-python-headless", "ray", "pyarrow",
          "gymnasium", "dm-env", "playwright", "mkdocs-material", "ruff")
"""The packages whose versions the closing notes and the golden files name."""


def locked_versions() -> dict[str, set[str]]:
    """Each package of uv.lock -> its versions (one per Python range where the lock forks)."""
    versions: dict[str, set[str]] = {}
    for package in tomllib.loads((REPO / "uv.lock").read_text())["package"]:
        if "version" in package:
            versions.setdefault(canonicalize_name(package["name"]), set()).add(package["version"])
    return versions


def test_every_dependency_of_pyproject_is_locked_within_its_range():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    requirements = project["dependencies"] + [r for extra in project["optional-dependencies"].values() for r in extra]
    versions = locked_versions()
    for line in requirements:
        requirement = Requirement(line)
        name = canonicalize_name(requirement.name)
        assert name in versions, f"{name} is not in uv.lock: run make lock"
        assert all(requirement.specifier.contains(v) for v in versions[name]), (
            f"uv.lock has {name} {versions[name]}, outside pyproject's {requirement.specifier}: run make lock")


@pytest.mark.skipif(os.environ.get("FOLLOWER_LATEST") == "1", reason="make test-latest runs the newest versions")
def test_this_environment_holds_the_locked_versions():
    versions = locked_versions()
    for name in LOCKED:
        assert version(name) in versions[canonicalize_name(name)], (
            f"{name} {version(name)} is installed, uv.lock has {versions[canonicalize_name(name)]}: "
            "run make setup (it installs the lock)")


def test_the_car_installs_the_locked_filterpy():
    lines = [line.split(";")[0].strip() for line in (REPO / "deploy" / "requirements-car.txt").read_text().splitlines()]
    pins = dict(line.split("==") for line in lines if line)
    assert pins == {"filterpy": next(iter(locked_versions()["filterpy"]))}
    assert "deploy/requirements-car.txt" in (REPO / "deploy" / "install.sh").read_text()
