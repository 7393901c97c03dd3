"""Scenarios as data files: ``NAME.toml``, and the truck's ``NAME.leader_path.csv`` beside it.

The 2019 runs' scenarios ship in ``twin/scenario/scenario_data/`` (written by ``twin make-scenario``, which
rebuilds them from a run folder or an overhead calibration; ``calibration.runs.scenario_make``). A file:

    name = "left-turn-2019"
    description = "..."
    source = "run leftTurnKalman"          # where the numbers came from
    duration_s = 8.83
    sheet_raised_s = [[1.59, 2.2]]         # (from, to) of the black sheet, s; optional
    sheet_speed_mps = 0.5                  # its edge slides across the line of sight; optional: instant
    leader_path = "left-turn-2019.leader_path.csv"   # the truck moves along it (twin.sim.leader_path_file) ...

    [follower_start]                       # optional: default behind the leader
    x_m = -2.0
    y_m = -1.6
    yaw_deg = 30.0

    [leader_start]                         # ... or starts here (the path's first pose when it has one)
    x_m = 0.3
    y_m = -0.897
    yaw_deg = 0.0

    [[segment]]                            # ... and drives the program (twin.scenario.scenario_types.Segment)
    duration_s = 30.0
    speed_mps = 0.31
    turn_radius_m = 0.897                  # positive to the left; inf straight

Floats are written with ``repr`` (exact round trip). ``twin`` reads these files only; it never
imports ``calibration``. They are read and their values written through ``controller.tomlfile``
(which loads neither filterpy nor SciPy, so ``twin list`` stays light).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from controller.tomlfile import brief, load_toml, toml_comment, toml_value
from twin.scenario.scenario_types import Scenario, Segment, check_sheet_speed_mps
from twin.sim.leader_path_file import MAX_TRUCK_SPEED_MPS, read_leader_path
from twin.sim.limits import check_duration_s
from twin.sim.pose import Pose2D
from twin.sim.room import check_on_floor

SCENARIO_DIR = Path(__file__).with_name("scenario_data")
"""The package's scenario files (package data): the 2019 runs', rebuilt by ``make scenarios``."""
PATH_SUFFIX = ".leader_path.csv"
"""A scenario's truck path: ``NAME.leader_path.csv`` beside ``NAME.toml``."""
_KEYS = {"name", "description", "source", "duration_s", "sheet_raised_s", "sheet_speed_mps", "leader_path",
         "follower_start", "leader_start", "segment"}
_POSE_KEYS = ("x_m", "y_m", "yaw_deg")
_SEGMENT_KEYS = ("duration_s", "speed_mps", "turn_radius_m")


def _number(value: Any, where: str, *, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where}: expected a number, got {brief(value)}")
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f"{where}: expected a finite number, got {value}")
    return float(value)


def _text(tables: dict, key: str) -> str:
    value = tables.get(key, "")
    if not isinstance(value, str):
        raise ValueError(f"{key}: expected a string, got {brief(value)}")
    return value


def _pose(table: Any, where: str) -> Pose2D:
    if not isinstance(table, dict) or set(table) != set(_POSE_KEYS):
        raise ValueError(f"[{where}]: expected exactly the keys {', '.join(_POSE_KEYS)}")
    pose = Pose2D(*(_number(table[k], f"{where}.{k}") for k in _POSE_KEYS))
    check_on_floor(pose.x_m, pose.y_m, f"[{where}]")
    return pose


def _spans(value: Any, duration_s: float) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list):
        raise ValueError(f"sheet_raised_s: expected a list of [from, to] pairs, got {brief(value)}")
    spans = []
    for i, span in enumerate(value):
        if not isinstance(span, list) or len(span) != 2:
            raise ValueError(f"sheet_raised_s[{i}]: expected [from, to], got {brief(span)}")
        start, end = (_number(v, f"sheet_raised_s[{i}]") for v in span)
        if not 0.0 <= start < end or start > duration_s:
            raise ValueError(f"sheet_raised_s[{i}]: expected 0 <= from < to and from <= duration_s, got {span}")
        spans.append((start, end))
    return tuple(spans)


def _segments(value: Any) -> tuple:
    if not isinstance(value, list):
        raise ValueError(f"segment: expected [[segment]] tables, got {brief(value)}")
    segments = []
    for i, table in enumerate(value):
        if not isinstance(table, dict) or not set(table) <= set(_SEGMENT_KEYS) or "duration_s" not in table:
            raise ValueError(f"segment {i + 1}: expected duration_s and optionally speed_mps, turn_radius_m")
        duration = _number(table["duration_s"], f"segment {i + 1}.duration_s")
        speed = _number(table.get("speed_mps", 0.0), f"segment {i + 1}.speed_mps")
        radius = _number(table.get("turn_radius_m", math.inf), f"segment {i + 1}.turn_radius_m", allow_inf=True)
        if duration <= 0 or radius == 0:
            raise ValueError(f"segment {i + 1}: duration_s must be > 0 and turn_radius_m non-zero")
        check_duration_s(duration, f"segment {i + 1}.duration_s")
        if not 0 <= speed <= MAX_TRUCK_SPEED_MPS:
            raise ValueError(f"segment {i + 1}.speed_mps: expected 0 to the truck's {MAX_TRUCK_SPEED_MPS:g} m/s, "
                             f"got {speed:g}")
        segments.append(Segment(duration, speed, radius))
    return tuple(segments)


def read_scenario(path: str | Path) -> Scenario:
    """The scenario of a ``NAME.toml``; a bad file raises ``ValueError`` naming it and the key."""
    path = Path(path)

    def build(tables: dict) -> Scenario:
        unknown = set(tables) - _KEYS
        if unknown:
            raise ValueError(f"unknown key(s) {', '.join(sorted(unknown))}; "
                             f"expected some of {', '.join(sorted(_KEYS))}")
        name = _text(tables, "name")
        if not name:
            raise ValueError("name: missing")
        duration = check_duration_s(_number(tables.get("duration_s"), "duration_s"))
        segments = _segments(tables.get("segment", []))
        leader_path = None
        if "leader_path" in tables:
            if segments or "leader_start" in tables:
                raise ValueError("a scenario has a leader_path or a leader_start with segments, not both")
            csv_name = _text(tables, "leader_path")
            if Path(csv_name).name != csv_name or not csv_name:
                raise ValueError(f"leader_path: expected a file name beside this file, got {brief(csv_name)}")
            leader_path = read_leader_path(path.parent / csv_name)
            leader_start = Pose2D(*leader_path.pose_at(0.0))
        else:
            leader_start = _pose(tables.get("leader_start"), "leader_start")
        start = _pose(tables["follower_start"], "follower_start") if "follower_start" in tables else None
        return Scenario(name=name, description=_text(tables, "description"), duration_s=duration,
                        leader_start=leader_start, segments=segments,
                        sheet_raised_s=_spans(tables.get("sheet_raised_s", []), duration),
                        sheet_speed_mps=(check_sheet_speed_mps(tables["sheet_speed_mps"])
                                         if "sheet_speed_mps" in tables else None),
                        leader_path=leader_path, start=start, source=_text(tables, "source") or None)

    return load_toml(path, build, "scenario")


def user_scenario_dir() -> Path:
    """Where ``twin make-scenario`` writes a user's scenarios and every command finds them:
    ``$XDG_DATA_HOME/follower-twin/scenarios``, by default ``~/.local/share/follower-twin/scenarios``."""
    base = os.environ.get("XDG_DATA_HOME")
    data = Path(base) if base and os.path.isabs(base) else Path.home() / ".local" / "share"
    return data / "follower-twin" / "scenarios"


def folder_scenarios(folder: Path) -> tuple[list[Scenario], list[str]]:
    """Every ``*.toml`` scenario in ``folder`` (none when it is missing), by name, and one line per file that
    cannot be read: it is skipped, and the others load."""
    scenarios, problems = [], []
    for path in sorted(folder.glob("*.toml")):
        try:
            scenarios.append(read_scenario(path))
        except ValueError as err:
            problems.append(f"{err}; skipped")
    return sorted(scenarios, key=lambda s: s.name), problems


def _pose_table(name: str, pose: Pose2D) -> list[str]:
    return ["", f"[{name}]", *(f"{k} = {toml_value(float(v))}" for k, v in zip(_POSE_KEYS, pose))]


def write_scenario(scenario: Scenario, folder: str | Path, header: str) -> Path:
    """``folder/NAME.toml`` (and ``NAME.leader_path.csv`` when the truck follows a path); ``header``
    becomes its first comment lines. Returns the TOML's path; ``read_scenario`` gives ``scenario`` back."""
    folder = Path(folder)
    lines = toml_comment(header).splitlines()
    lines += [f"name = {toml_value(str(scenario.name))}", f"description = {toml_value(str(scenario.description))}"]
    if scenario.source:
        lines.append(f"source = {toml_value(str(scenario.source))}")
    lines.append(f"duration_s = {toml_value(float(scenario.duration_s))}")
    if scenario.sheet_raised_s:
        pairs = ", ".join(f"[{toml_value(float(a))}, {toml_value(float(b))}]" for a, b in scenario.sheet_raised_s)
        lines.append(f"sheet_raised_s = [{pairs}]")
    if scenario.sheet_speed_mps is not None:
        lines.append(f"sheet_speed_mps = {toml_value(float(scenario.sheet_speed_mps))}")
    if scenario.leader_path is not None:
        csv_name = scenario.name + PATH_SUFFIX
        scenario.leader_path.write_csv(folder / csv_name)
        lines.append(f"leader_path = {toml_value(str(csv_name))}")
    if scenario.start is not None:
        lines += _pose_table("follower_start", scenario.start)
    if scenario.leader_path is None:
        lines += _pose_table("leader_start", scenario.leader_start)
        for segment in scenario.segments:
            lines += ["", "[[segment]]", *(f"{k} = {toml_value(float(getattr(segment, k)))}" for k in _SEGMENT_KEYS)]
    path = folder / f"{scenario.name}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
