"""The byte-for-byte guard: short closed-loop runs give the telemetry.csv shipped in tests/data/golden/.

Each run is ``twin run SCENARIO --seed SEED --duration 3 [--set AXIS=VALUE]`` (the paper preset, the
default camera). On the platform and library versions the files were recorded with
(``tests/data/golden/recorded_with.json``) the bytes must match exactly, so a refactoring that changes
one bit of the physics, the rendering, the controller or the CSV format fails here, naming the first line
and the columns that differ. On any other platform or version set (another numpy's summation order,
another MuJoCo's solver build), whole-number, boolean and text columns must still match exactly and
every float within ``FLOAT_RTOL`` relative plus ``FLOAT_ATOL`` in its own unit (m, deg, px, duty, s):
library updates move the 14th significant digit, while a real change of behaviour moves it by far more
(``test_a_millionth_of_a_volt_is_caught_by_the_tolerance``).

A change of physics or rendering made on purpose (new model numbers, a new texture, a new
exposure) must regenerate the files deliberately, in the same commit, with one command::

    .venv/bin/python -m pytest tests/test_golden_telemetry.py --regenerate-golden

(``make golden`` runs the same) and the diff of tests/data/golden/ shows what the change did.
"""
from __future__ import annotations

import csv
import json
import platform
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from controller.params import preset
from controller.telemetry import parse_telemetry
from twin.run import RunConfig, run
from twin.scenario.catalog import get_scenario
from twin.sim.chassis_params import model_chassis
from twin.sweep.run_axes import apply_axes

GOLDEN_DIR = Path(__file__).with_name("data") / "golden"
GOLDEN_RUNS = (("circle", 0), ("circle", 1), ("straight", 0), ("straight", 1), ("left-turn", 0))
"""(scenario, seed): a turn past the bright window and a straight run, two noise and jitter seeds each,
and a turn in a dimmer room with dropped frames (``GOLDEN_SETTINGS``)."""
GOLDEN_SETTINGS = {"left-turn": {"scene.light_level": 0.7, "fault.drop_probability": 0.1}}
"""``twin run --set`` axes of a golden run: a look's own model and the faults' columns are guarded too."""
GOLDEN_DURATION_S = 3.0
REGENERATE = "make golden (pytest tests/test_golden_telemetry.py --regenerate-golden)"
RECORDED_WITH = GOLDEN_DIR / "recorded_with.json"
"""The platform and the versions of the libraries that compute the telemetry, when the files were written."""
NUMERIC_PACKAGES = ("mujoco", "dm-control", "numpy", "scipy", "filterpy", "opencv-python-headless")
FLOAT_RTOL = 1e-9
"""Relative tolerance of a float cell off the recording platform (library updates: at most 5e-12 absolute)."""
FLOAT_ATOL = 1e-9
"""Absolute floor in the column's unit (a nanometre, a nano-degree, a billionth of a duty), for cells near 0."""


def this_platform() -> dict:
    """What decides the last bits of a float: the machine, its SIMD, the interpreter and the numeric libraries."""
    from numpy._core._multiarray_umath import __cpu_features__

    return {"machine": platform.machine(), "system": platform.system(),
            "cpu_features": sorted(name for name, present in __cpu_features__.items() if present),
            "python": ".".join(map(str, sys.version_info[:2])),
            "packages": {name: version(name) for name in NUMERIC_PACKAGES}}


def recorded_platform() -> dict:
    return json.loads(RECORDED_WITH.read_text()) if RECORDED_WITH.is_file() else {}


def golden_path(scenario: str, seed: int) -> Path:
    return GOLDEN_DIR / f"{scenario}_seed{seed}.csv"


def run_telemetry(scenario: str, seed: int, out_dir: Path) -> bytes:
    """The telemetry.csv bytes of the run, written the way ``twin run`` writes them."""
    config = RunConfig(get_scenario(scenario), preset("paper"), seed=seed, duration_s=GOLDEN_DURATION_S,
                       preset_name="paper")
    config = apply_axes(config, GOLDEN_SETTINGS.get(scenario, {}))
    run(config, out_dir)
    return (out_dir / "telemetry.csv").read_bytes()


def first_difference(expected: bytes, got: bytes) -> str:
    """Where two telemetry files part: the first differing line and the columns that differ on it."""
    old, new = expected.decode().splitlines(), got.decode().splitlines()
    if old[:1] != new[:1]:
        return f"the header differs: {new[:1]} instead of {old[:1]}"
    header = old[0].split(",")
    for number, (a, b) in enumerate(zip(old, new), start=1):
        if a != b:
            cells = zip(header, next(csv.reader([a])), next(csv.reader([b])))
            changed = [f"{name} {x} -> {y}" for name, x, y in cells if x != y]
            return f"line {number} (t_s {a.split(',')[0]}) differs: " + "; ".join(changed[:6])
    return f"{len(new)} lines instead of {len(old)}"


def tolerance_difference(expected: bytes, got: bytes) -> str:
    """Where two telemetry files part beyond ``FLOAT_RTOL``/``FLOAT_ATOL`` ("" if nowhere).

    Floats are compared within the tolerance; whole numbers, flags and text exactly.
    """
    old, new = parse_telemetry(expected.decode(), "golden"), parse_telemetry(got.decode(), "run")
    if list(old) != list(new):
        return f"the columns differ: {list(new)} instead of {list(old)}"
    if len(old["t_s"]) != len(new["t_s"]):
        return f"{len(new['t_s'])} rows instead of {len(old['t_s'])}"
    for name, a in old.items():
        b = new[name]
        if a.dtype == np.float64:
            bad = ~np.isclose(b, a, rtol=FLOAT_RTOL, atol=FLOAT_ATOL, equal_nan=True)
        else:
            bad = a != b
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            return f"row {row} (t_s {old['t_s'][row]}): {name} {a[row]!r} -> {b[row]!r}"
    return ""


@pytest.mark.parametrize(("scenario", "seed"), GOLDEN_RUNS)
def test_a_short_run_gives_the_golden_telemetry_byte_for_byte(scenario, seed, tmp_path, request):
    got = run_telemetry(scenario, seed, tmp_path)
    path = golden_path(scenario, seed)
    if request.config.getoption("regenerate_golden"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(got)
        RECORDED_WITH.write_text(json.dumps(this_platform(), indent=2) + "\n")
        pytest.skip(f"{path} regenerated")
    assert path.is_file(), f"{path} is missing: run {REGENERATE}"
    expected = path.read_bytes()
    if recorded_platform() == this_platform():
        assert got == expected, (f"{scenario} seed {seed}: the telemetry changed, {first_difference(expected, got)}. "
                                 f"If the change of behaviour is intended, regenerate: {REGENERATE}")
    else:
        difference = tolerance_difference(expected, got)
        assert not difference, (f"{scenario} seed {seed}: the telemetry changed beyond the tolerance of another "
                                f"platform or library version ({recorded_platform()} -> {this_platform()}): "
                                f"{difference}. If the change of behaviour is intended, regenerate: {REGENERATE}")


def test_the_golden_runs_see_the_ball_and_move():
    """The shipped files are real runs, not empty ones: the ball is seen and the car drives."""
    from controller.telemetry import read_telemetry

    for scenario, seed in GOLDEN_RUNS:
        columns = read_telemetry(golden_path(scenario, seed))
        assert len(columns["t_s"]) >= 25  # 3 s at 10 Hz
        assert columns["visible"].mean() > 0.5
        assert (columns["duty_left"] + columns["duty_right"]).max() > 1.0


def test_the_golden_files_say_what_they_were_recorded_with():
    recorded = recorded_platform()
    assert set(recorded) == {"machine", "system", "cpu_features", "python", "packages"}
    assert set(recorded["packages"]) == set(NUMERIC_PACKAGES)


def test_a_millionth_of_a_volt_is_caught_by_the_tolerance(tmp_path):
    """A real change of behaviour as small as 1e-6 of the battery's EMF is far outside the tolerance."""
    config = RunConfig(get_scenario("circle"), preset("paper"), seed=0, duration_s=GOLDEN_DURATION_S,
                       preset_name="paper")
    emf_v = model_chassis().battery_emf_v
    run(apply_axes(config, {"twin.battery_emf_v": emf_v * (1 + 1e-6)}), tmp_path)
    got = (tmp_path / "telemetry.csv").read_bytes()
    assert tolerance_difference(golden_path("circle", 0).read_bytes(), got) != ""


def test_the_tolerance_passes_float_noise_and_names_a_changed_cell():
    expected = golden_path("straight", 0).read_bytes()
    lines = expected.decode().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    row = lines[5].rstrip("\n").split(",")
    column = header.index("follower_x_m")
    noisy = row.copy()
    noisy[column] = repr(float(row[column]) * (1 + 1e-12))
    assert tolerance_difference(expected, "".join(lines[:5] + [",".join(noisy) + "\n"] + lines[6:]).encode()) == ""
    moved = row.copy()
    moved[column] = repr(float(row[column]) + 1e-6)
    difference = tolerance_difference(expected, "".join(lines[:5] + [",".join(moved) + "\n"] + lines[6:]).encode())
    assert difference.startswith("row 4 ") and "follower_x_m" in difference
    frame = header.index("frame")
    whole = row.copy()
    whole[frame] = str(int(row[frame]) + 1)
    assert "frame" in tolerance_difference(expected, "".join(lines[:5] + [",".join(whole) + "\n"] + lines[6:]).encode())


def test_the_difference_names_the_line_and_the_column():
    expected = b"t_s,frame,duty_left\n0.1,0,0.5\n0.2,1,0.6\n"
    got = b"t_s,frame,duty_left\n0.1,0,0.5\n0.2,1,0.7\n"
    assert first_difference(expected, got) == "line 3 (t_s 0.2) differs: duty_left 0.6 -> 0.7"
    assert first_difference(expected, expected + b"0.3,2,0.6\n") == "4 lines instead of 3"
