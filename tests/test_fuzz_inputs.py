"""The commands' file inputs fuzzed (hypothesis): sweep specs, scenario files, overhead calibrations, leader paths,
results.csv and run folders. Each reader either gives back values inside their physical bounds or raises one
``ValueError`` line that starts with the file's path: never another exception, never more than
``PEAK_BYTES`` of memory, never a value outside its bound accepted silently.

The bounds are the ones the commands' ``--help`` states: seeds 0-4294967295, at most 100000 cells; the
room's floor (models/arena/room.xml: 6 m x 5 m about the origin), the truck at most 2 m/s; a run at most an
hour; the overhead camera's 1280 x 720 frame; PWM duties in [0, 1] (Eq. 5).
"""
from __future__ import annotations

import copy
import csv
import io
import json
import math
import tracemalloc
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from tests.cli_support import address_space_capped, write_follower_log

MAX_SEED = 2 ** 32 - 1
MAX_CELLS = 100_000
ROOM_HALF_M = (3.0, 2.5)
MAX_TRUCK_SPEED_MPS = 2.0
MAX_DURATION_S = 3600.0
IMAGE_PX = (1280, 720)
PEAK_BYTES = 200 << 20
"""A reader of a file of a few kB may use this much at most (a count inside it never sizes an allocation)."""
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
"""Few examples, the same ones every run (the suite stays fast and its outcome fixed)."""

NUMBERS = st.one_of(st.integers(-3, 5), st.sampled_from([0, -1, 2 ** 31, MAX_SEED + 1, 2 ** 63, 2 ** 64, 10 ** 9,
                                                          10 ** 23]),
                    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e300, -1e300, 5e-324]))
SCALARS = st.one_of(NUMBERS, st.booleans(), st.text(max_size=6))


# ---------------------------------------------------------------- writing what hypothesis draws

def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML's basic-string escapes
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def _toml(top: dict[str, Any], tables: dict[str, dict[str, Any]] = (), arrays: dict[str, list] = ()) -> str:
    lines = [f"{k} = {_toml_value(v)}" for k, v in top.items()]
    for name, table in dict(tables).items():
        lines += [f"[{name}]", *(f"{k} = {_toml_value(v)}" for k, v in table.items())]
    for name, entries in dict(arrays).items():
        for entry in entries:
            lines += [f"[[{name}]]", *(f"{k} = {_toml_value(v)}" for k, v in entry.items())]
    return "\n".join(lines) + "\n"


def _count(outcome: str) -> None:
    """Tell hypothesis's statistics (``--hypothesis-show-statistics``) how often the reader accepted."""
    if currently_in_test_context():
        event(outcome)


def _read(path: Path, reader: Callable[[Path], Any]) -> Any:
    """``reader(path)`` under a memory watch: its value, or None for a one-line ValueError naming ``path``."""
    tracemalloc.start()
    try:
        with address_space_capped(4 * PEAK_BYTES):
            value = reader(path)
        _count("accepted")
        return value
    except ValueError as err:
        message = str(err)
        assert message.startswith(str(path)) and "\n" not in message and len(message) < 1000, message
        _count("refused")
        return None
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < PEAK_BYTES, f"{peak / 2 ** 20:.0f} MiB to read {path}"


def _written(tmp_path_factory: pytest.TempPathFactory, name: str, text: str) -> Path:
    """``text`` written as ``name`` in a new folder of its own."""
    path = tmp_path_factory.mktemp("fuzzed") / name
    path.write_text(text, encoding="utf-8")
    return path


def _in_room(x_m: float, y_m: float) -> bool:
    return abs(x_m) <= ROOM_HALF_M[0] and abs(y_m) <= ROOM_HALF_M[1]


# ---------------------------------------------------------------- mutations of good files

MUTANTS = st.one_of(NUMBERS, SCALARS, st.lists(NUMBERS, max_size=3), st.fixed_dictionaries({"start": NUMBERS,
                                                                                             "count": NUMBERS}))
"""What a mutation puts in place of a value: numbers out of every bound, other types, lists, tables."""


def _leaves(data: Any) -> list[tuple[Any, Any]]:
    """(container, key) of every value inside ``data``'s tables and lists, the containers themselves too."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    out = []
    for key, value in items:
        out.append((data, key))
        out += _leaves(value)
    return out


@st.composite
def mutated(draw, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` (a good file's tables) with 0 to 3 of its values replaced, deleted or a key added."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.sampled_from([0, 1, 0, 1, 2, 3]))):
        container, key = draw(st.sampled_from(_leaves(data)))
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if action == "delete" and isinstance(container, dict):
            del container[key]
        elif action == "add" and isinstance(container, dict):
            container[draw(st.sampled_from(["colour", "focal_mm", "seed", "scale", "count"]))] = draw(MUTANTS)
        else:
            container[key] = draw(MUTANTS)
    return data


def _document(data: dict[str, Any]) -> str:
    """A parsed TOML document written back: its scalars, then its tables, then its arrays of tables."""
    def array_of_tables(value: Any) -> bool:
        return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)

    return _toml({k: v for k, v in data.items() if not isinstance(v, dict) and not array_of_tables(v)},
                 {k: v for k, v in data.items() if isinstance(v, dict)},
                 {k: v for k, v in data.items() if array_of_tables(v)})


# ---------------------------------------------------------------- sweep specs

GOOD_SPEC = {"name": "fuzz", "seeds": 2, "duration_s": 0.3,
             "test": [{"name": "a", "scenario": "straight"}, {"name": "b", "scenario": "circle", "kalman": False}],
             "grid": {"camera.rate_hz": [5.0, 10.0]},
             "random": {"samples": 2, "seed": 1, "camera.latency_s": [0.05, 0.2]},
             "randomize": {"seed": 0, "scene.light_level": [0.7, 1.3], "twin.tyre_friction": {"scale": [0.9, 1.1]}}}
"""16 cells: two tests, two camera rates, two random samples, two seeds."""
HUGE_GRID = {"grid": {f"camera.{axis}": [0.05 + 1e-5 * i for i in range(1000)] for axis in ("latency_s", "jitter_s",
                                                                                            "rate_hz")}}


def sweep_specs() -> st.SearchStrategy[str]:
    return st.one_of(mutated(GOOD_SPEC), mutated({**GOOD_SPEC, **HUGE_GRID})).map(_document)


@FUZZ
@given(text=sweep_specs())
@example(text='seeds = 1000000000\n[[test]]\nscenario = "straight"\n')
@example(text='seeds = {start = 0, count = 100001}\n[[test]]\nscenario = "straight"\n')
def test_a_fuzzed_sweep_spec_is_cells_within_bounds_or_one_line(tmp_path_factory, text):
    from twin.sweep.spec import load_spec

    spec = _read(_written(tmp_path_factory, "spec.toml", text), load_spec)
    if spec is None:
        return
    assert 1 <= len(spec.cells) <= MAX_CELLS
    for cell in spec.cells:
        assert 0 <= cell.axes["seed"] <= MAX_SEED
        numbers = [v for v in cell.axes.values() if isinstance(v, float)]
        assert all(math.isfinite(v) for v in numbers), cell.axes
        duration = cell.axes.get("duration_s")
        assert duration is None or 0 < duration <= MAX_DURATION_S


# ---------------------------------------------------------------- scenario files

GOOD_SCENARIO = {"name": "fuzzed", "description": "a program", "duration_s": 5.0, "sheet_raised_s": [[1.0, 2.0]],
                 "follower_start": {"x_m": -1.0, "y_m": 0.0, "yaw_deg": 0.0},
                 "leader_start": {"x_m": 0.0, "y_m": 0.0, "yaw_deg": 0.0},
                 "segment": [{"duration_s": 5.0, "speed_mps": 0.3, "turn_radius_m": 1.0}]}
GOOD_PATH_SCENARIO = {"name": "fuzzed", "duration_s": 2.0, "leader_path": "path.csv"}


def scenario_files() -> st.SearchStrategy[str]:
    return st.one_of(mutated(GOOD_SCENARIO), mutated(GOOD_PATH_SCENARIO)).map(_document)


@FUZZ
@example(text=_document({**GOOD_SCENARIO, "leader_start": {"x_m": 1e300, "y_m": 0.0, "yaw_deg": 0.0}}), path_rows=2,
         x_m=0.1)
@given(text=scenario_files(), path_rows=st.integers(2, 5), x_m=st.one_of(st.just(0.1), NUMBERS))
def test_a_fuzzed_scenario_file_is_a_scenario_in_the_room_or_one_line(tmp_path_factory, text, path_rows, x_m):
    from twin.scenario.scenario_files import read_scenario

    folder = tmp_path_factory.mktemp("scenario")
    rows = [(0.5 * k, x_m if k == 1 else 0.1 * k, 0.0, 0.0, "seen") for k in range(path_rows)]
    _write_path(folder / "path.csv", rows)
    path = folder / "fuzzed.toml"
    path.write_text(text, encoding="utf-8")
    scenario = _read(path, read_scenario)
    if scenario is None:
        return
    assert 0 < scenario.duration_s <= MAX_DURATION_S
    for pose in (scenario.leader_start, scenario.start):
        assert pose is None or _in_room(pose.x_m, pose.y_m), pose
    for segment in scenario.segments:
        assert 0 < segment.duration_s <= MAX_DURATION_S and 0 <= segment.speed_mps <= MAX_TRUCK_SPEED_MPS
    for start, end in scenario.sheet_raised_s:
        assert 0 <= start < end and start <= scenario.duration_s
    if scenario.leader_path is not None:
        _check_path(scenario.leader_path)


# ---------------------------------------------------------------- leader paths

def _write_path(path: Path, rows: list[tuple], header: str = "t_s,x_m,y_m,yaw_deg,source") -> Path:
    with open(path, "w", newline="", encoding="utf-8") as f:
        f.write(header + "\n")
        csv.writer(f).writerows(rows)
    return path


def _check_path(leader) -> None:
    t, x, y = leader.t_s, leader.x_m, leader.y_m
    assert np.all(np.isfinite(t)) and np.all(np.diff(t) > 0) and t[0] >= 0
    assert all(_in_room(a, b) for a, b in zip(x, y))
    assert np.all(np.hypot(np.diff(x), np.diff(y)) / np.diff(t) <= MAX_TRUCK_SPEED_MPS * (1 + 1e-9))
    assert np.all(np.isfinite(leader.yaw_deg))


CELLS = st.one_of(NUMBERS.map(repr), st.sampled_from(["", "nan", "1e309", " 0.5", "0x10", "1_000", "seen", "filled"]),
                  st.text(max_size=4))


GOOD_PATH = [[repr(0.1 * k), repr(-1.0 + 0.03 * k), repr(0.5 - 0.01 * k), repr(2.0 * k), "seen" if k % 3 else "filled"]
             for k in range(6)]
"""Six rows of a truck at 0.3 m/s across the floor."""


@FUZZ
@given(rows=st.integers(0, 6), edits=st.lists(st.tuples(st.integers(0, 5), st.integers(0, 4), CELLS), max_size=3),
       header=st.sampled_from(["t_s,x_m,y_m,yaw_deg,source", "t_s,x_m,y_m,yaw_deg,source", "t_s,x_m,y_m,yaw_deg",
                               "x_m,t_s,y_m,yaw_deg,source", ""]))
@example(rows=2, edits=[(1, 1, "2.9"), (1, 0, "0.1"), (0, 1, "0.0")], header="t_s,x_m,y_m,yaw_deg,source")
@example(rows=3, edits=[(2, 1, "1e300")], header="t_s,x_m,y_m,yaw_deg,source")
def test_a_fuzzed_leader_path_is_on_the_floor_at_a_trucks_speed_or_one_line(tmp_path_factory, rows, edits, header):
    from twin.sim.leader_path_file import read_leader_path

    table = copy.deepcopy(GOOD_PATH[:rows])
    for row, column, cell in edits:
        if row < len(table):
            table[row][column] = cell
    path = _write_path(tmp_path_factory.mktemp("path") / "leader_path.csv", table, header)
    leader = _read(path, read_leader_path)
    if leader is not None:
        _check_path(leader)


def test_a_leader_path_too_large_to_be_one_is_refused_unread(tmp_path):
    from twin.sim.leader_path_file import read_leader_path

    path = tmp_path / "leader_path.csv"
    with open(path, "wb") as f:
        f.truncate(1 << 33)  # 8 GiB, sparse: nothing of it on disk
    assert _read(path, read_leader_path) is None


# ---------------------------------------------------------------- overhead calibrations

GOOD_CALIBRATION = {
    "name": "fuzzed", "camera": {"focal_px": 1030.0, "height_m": 1.0485, "pitch_deg": 27.974},
    "labels": {"floor_polygon_px": [[0, 220], [100, 200], [110, 45], [1280, 45], [1280, 720], [0, 720]],
               "ball_start_px": [856, 96], "ball_start_diameter_px": 30, "follower_start_px": [1132, 118],
               "truck_hubs_px": [827, 169.5], "ball_over_hubs_px": [851.5, 103]},
    "alignment": {"still_until_s": 6.5},
    "length": [{"what": "tyre", "video_t_s": 15.0, "a_px": [517, 307], "b_px": [517, 334], "z_m": 0.0325,
                "length_m": 0.065}]}
"""data/overhead/30sCircle.toml without its fitted circles."""


def overhead_calibrations() -> st.SearchStrategy[str]:
    return mutated(GOOD_CALIBRATION).map(_document)


def _in_image(u_px: float, v_px: float) -> bool:
    return 0 <= u_px <= IMAGE_PX[0] and 0 <= v_px <= IMAGE_PX[1]


@FUZZ
@given(text=overhead_calibrations())
@example(text=_document({**GOOD_CALIBRATION, "labels": {**GOOD_CALIBRATION["labels"], "ball_start_diameter_px": 0}}))
@example(text=_document({**GOOD_CALIBRATION, "labels": {**GOOD_CALIBRATION["labels"], "floor_polygon_px": [[1, 1]]}}))
def test_a_fuzzed_overhead_calibration_is_in_the_frame_or_one_line(tmp_path_factory, text):
    from calibration.overhead.tracks import load_calibration

    run = _read(_written(tmp_path_factory, "run.toml", text), load_calibration)
    if run is None:
        return
    assert "colour" not in text and "focal_mm" not in text  # an unknown key is refused, not ignored
    assert len(run.floor_polygon_px) >= 3 and all(_in_image(u, v) for u, v in run.floor_polygon_px)
    assert _in_image(*run.ball_start_px) and _in_image(*run.follower_start_px)
    assert 0 < run.ball_start_diameter_px <= IMAGE_PX[1]
    assert math.isfinite(run.still_until_s) and run.still_until_s >= 0
    assert 0 < run.ball_height_m < run.camera.height_m


# ---------------------------------------------------------------- results.csv

@pytest.fixture(scope="module")
def results_columns() -> dict:
    from twin.sweep.results import columns_for

    return columns_for({"scenario": str, "seed": int, "camera.rate_hz": float})


def _good_row(columns: dict, cell: int) -> list[str]:
    values = {"cell": str(cell), "test": "c", "sample": "0", "key": f"{cell:016x}", "status": "ok", "error": "",
              "attempts": "1", "scenario": "straight", "seed": str(cell)}
    return [values.get(name, {int: "3", float: "0.25", bool: "true", str: "x"}[kind]) for name, kind in columns.items()]


@FUZZ
@given(n_rows=st.integers(0, 4), cut=st.lists(st.tuples(st.integers(0, 3), st.integers(0, 400)), max_size=2),
       edits=st.lists(st.tuples(st.integers(0, 3), st.integers(0, 60), CELLS), max_size=3),
       garbage=st.one_of(st.just(b""), st.binary(max_size=8)))
@example(n_rows=3, cut=[(0, 60)], edits=[], garbage=b"")  # the first of three rows torn after its status
def test_a_fuzzed_results_csv_is_whole_rows_or_one_line(tmp_path_factory, results_columns, n_rows, cut, edits, garbage):
    from twin.sweep.results import ResultsStore

    rows = [_good_row(results_columns, i) for i in range(n_rows)]
    for row, column, cell in edits:
        if row < len(rows):
            rows[row][min(column, len(rows[row]) - 1)] = cell
    lines = [",".join(results_columns)] + [_csv_line(row) for row in rows]
    for row, at in cut:  # a line torn part way (the writer killed), the rest written after it
        if row + 1 < len(lines):
            lines[row + 1] = lines[row + 1][:at]
    out = tmp_path_factory.mktemp("sweep")
    (out / "results.csv").write_bytes(("\n".join(lines) + "\n").encode("utf-8") + garbage)
    store = _read(out / "results.csv", lambda path: ResultsStore(path.parent, results_columns, resume=True))
    if store is None:
        return
    for row in store.rows:
        assert set(row) == set(results_columns), sorted(set(results_columns) - set(row))
        assert row["status"] in ("ok", "failed") and isinstance(row["key"], str) and row["key"]
        assert isinstance(row["cell"], int) and row["cell"] >= 0
        assert row["seed"] is None or -2 ** 63 <= row["seed"] < 2 ** 63  # what Parquet's int64 holds


def _csv_line(row: list[str]) -> str:
    line = io.StringIO()
    csv.writer(line, lineterminator="").writerow(row)
    return line.getvalue()


# ---------------------------------------------------------------- run folders

@pytest.fixture(scope="module")
def telemetry_text(tmp_path_factory) -> str:
    """A telemetry.csv as `follower-car run` writes it: the real Follower on frames with a ball now and then."""
    path = tmp_path_factory.mktemp("log") / "telemetry.csv"
    write_follower_log(path, frames=12, hidden_every=4, column_px=lambda i: 20 + 3 * i)
    return path.read_text(encoding="utf-8")


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(0, 12), st.integers(0, 25), CELLS), max_size=3),
       cut=st.one_of(st.none(), st.integers(0, 3000)), garbage=st.binary(max_size=6))
@example(edits=[(3, 13, "5.0")], cut=None, garbage=b"")  # duty_left, a PWM duty, of 5
def test_a_fuzzed_run_folder_is_a_run_within_bounds_or_one_line(tmp_path_factory, telemetry_text, edits, cut, garbage):
    from controller.runlog import load_run

    rows = list(csv.reader(io.StringIO(telemetry_text)))
    for row, column, cell in edits:
        if row < len(rows):
            rows[row][min(column, len(rows[row]) - 1)] = cell
    text = "".join(_csv_line(row) + "\n" for row in rows)
    folder = tmp_path_factory.mktemp("run")
    (folder / "telemetry.csv").write_bytes(text[:cut].encode("utf-8") + garbage)
    run = _read(folder, load_run)
    if run is None:
        return
    for name in ("duty_left", "duty_right"):
        duty = np.asarray(run.log[name], float)
        assert np.all((duty >= 0) & (duty <= 1)), duty
    assert run.log["visible"].dtype == bool and len(run.log["t_s"]) >= 1


def test_a_telemetry_csv_too_large_to_be_one_is_refused_unread(tmp_path):
    from controller.runlog import load_run

    with open(tmp_path / "telemetry.csv", "wb") as f:
        f.truncate(1 << 33)
    assert _read(tmp_path, load_run) is None
