"""The byte-for-byte guard: short closed-loop runs give exactly the telemetry.csv shipped in tests/data/golden/.

Each run is ``twin run SCENARIO --seed SEED --duration 3 [--set AXIS=VALUE]`` (the paper preset, the
default camera),
so a refactoring that changes one bit of the physics, the rendering, the controller or the CSV
format fails here, naming the first line and the columns that differ.

A change of physics or rendering made on purpose (new model numbers, a new texture, a new
exposure) must regenerate the files deliberately, in the same commit, with one command::

    .venv/bin/python -m pytest tests/test_golden_telemetry.py --regenerate-golden

(``make golden`` runs the same) and the diff of tests/data/golden/ shows what the change did.
"""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from controller.params import preset
from twin.axes import apply_axes
from twin.run import RunConfig, run
from twin.scenarios import get_scenario

GOLDEN_DIR = Path(__file__).with_name("data") / "golden"
GOLDEN_RUNS = (("circle", 0), ("circle", 1), ("straight", 0), ("straight", 1), ("left-turn", 0))
"""(scenario, seed): a turn past the bright window and a straight run, two noise and jitter seeds each,
and a turn in a dimmer room with dropped frames (``GOLDEN_SETTINGS``)."""
GOLDEN_SETTINGS = {"left-turn": {"scene.light_level": 0.7, "fault.drop_probability": 0.1}}
"""``twin run --set`` axes of a golden run: a look's own model and the faults' columns are guarded too."""
GOLDEN_DURATION_S = 3.0
REGENERATE = "make golden (pytest tests/test_golden_telemetry.py --regenerate-golden)"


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


@pytest.mark.parametrize(("scenario", "seed"), GOLDEN_RUNS)
def test_a_short_run_gives_the_golden_telemetry_byte_for_byte(scenario, seed, tmp_path, request):
    got = run_telemetry(scenario, seed, tmp_path)
    path = golden_path(scenario, seed)
    if request.config.getoption("regenerate_golden"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(got)
        pytest.skip(f"{path} regenerated")
    assert path.is_file(), f"{path} is missing: run {REGENERATE}"
    expected = path.read_bytes()
    assert got == expected, (f"{scenario} seed {seed}: the telemetry changed, {first_difference(expected, got)}. "
                             f"If the change of behaviour is intended, regenerate: {REGENERATE}")


def test_the_golden_runs_see_the_ball_and_move():
    """The shipped files are real runs, not empty ones: the ball is seen and the car drives."""
    from controller.telemetry import read_telemetry

    for scenario, seed in GOLDEN_RUNS:
        columns = read_telemetry(golden_path(scenario, seed))
        assert len(columns["t_s"]) >= 25  # 3 s at 10 Hz
        assert columns["visible"].mean() > 0.5
        assert (columns["duty_left"] + columns["duty_right"]).max() > 1.0


def test_the_difference_names_the_line_and_the_column():
    expected = b"t_s,frame,duty_left\n0.1,0,0.5\n0.2,1,0.6\n"
    got = b"t_s,frame,duty_left\n0.1,0,0.5\n0.2,1,0.7\n"
    assert first_difference(expected, got) == "line 3 (t_s 0.2) differs: duty_left 0.6 -> 0.7"
    assert first_difference(expected, expected + b"0.3,2,0.6\n") == "4 lines instead of 3"
