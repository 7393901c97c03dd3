"""Scenarios rebuilt from the 2019 data, written as ``twin/scenario/scenario_data`` files (``twin make-scenario``).

- From a run folder: the truck's path as ``twin reenact`` rebuilds it from the log
  (``calibration.runs.reenact.prepare``: the follower driven through the logged duties, plus the
  logged range and angle, Eq. 2, 13-14), the follower's start where that drive starts it, and
  the sheet over the log's blind spans that began inside the image (``obscured_spans``).
- From an overhead calibration with a ``[circle.truck]`` table (``data/overhead/30sCircle.toml``,
  fitted from the video by ``examples/overhead_fit.py``): the truck drives that circle's radius,
  speed and direction for its duration, about the centre of the invented ``circle`` scenario (where the
  room has space and the window is passed); the follower starts behind it, as in every invented test.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

from controller.tomlfile import load_toml
from twin.scenario.catalog import get_scenario
from twin.scenario.scenario_types import Scenario, Segment
from twin.sim.pose import Pose2D

CIRCLE_DURATION_S = 30.0
"""The report's circle test lasts 30 s (Section VI)."""
ROOM_CIRCLE = "circle"
"""The invented scenario whose circle's centre places the recorded circle in the twin's room."""


def from_run(run_dir: str | Path, name: str, description: str) -> Scenario:
    """The scenario of a recorded run: its rebuilt truck path (a twin-made run's own), its start, its sheet."""
    from calibration.runs.reenact import prepare

    reenactment, _ = prepare(run_dir)
    base, scale = reenactment.scenario, reenactment.range_scale
    how = "the twin's own truck path" if scale is None else f"the logged range x {scale.scale:.3f} ({scale.source})"
    return Scenario(name=name, description=description, duration_s=base.duration_s, leader_start=base.leader_start,
                    segments=(), sheet_raised_s=base.sheet_raised_s, leader_path=base.leader_path,
                    start=base.follower_start, source=f"run {Path(run_dir).resolve().name}, {how}")


def _circle_table(tables: dict[str, Any]) -> tuple[float, float, float]:
    """(radius m, speed m/s, sign: +1 counter-clockwise) of ``[circle.truck]``."""
    try:
        truck = tables["circle"]["truck"]
        radius, speed, direction = float(truck["radius_m"]), float(truck["speed_mps"]), truck["direction"]
    except (KeyError, TypeError):
        raise ValueError("expected a [circle.truck] table with radius_m, speed_mps and direction") from None
    if direction not in ("counter-clockwise", "clockwise"):
        raise ValueError(f"circle.truck.direction: expected counter-clockwise or clockwise, got {direction!r}")
    if not (0 < radius < 10 and 0 < speed < 1):
        raise ValueError(f"circle.truck: radius_m {radius} or speed_mps {speed} out of range")
    return radius, speed, 1.0 if direction == "counter-clockwise" else -1.0


def from_circle(calibration_toml: str | Path, name: str, description: str) -> Scenario:
    """The truck on the recorded circle (radius, speed, direction), placed about the room's circle centre."""
    radius_m, speed_mps, sign = load_toml(calibration_toml, _circle_table, "overhead calibration")
    room = get_scenario(ROOM_CIRCLE)
    room_radius = room.segments[0].turn_radius_m
    yaw = math.radians(room.leader_start.yaw_deg)
    center = (room.leader_start.x_m - room_radius * math.sin(yaw), room.leader_start.y_m + room_radius * math.cos(yaw))
    # start on the circle where the room's leader starts on its own (the same side), heading along it
    heading = yaw if sign > 0 else yaw + math.pi
    start = Pose2D(center[0] + radius_m * math.sin(yaw), center[1] - radius_m * math.cos(yaw),
                   math.degrees(math.atan2(math.sin(heading), math.cos(heading))))
    return Scenario(name=name, description=description, duration_s=CIRCLE_DURATION_S, leader_start=start,
                    segments=(Segment(CIRCLE_DURATION_S, speed_mps, sign * radius_m),),
                    source=f"overhead {Path(calibration_toml).name} [circle.truck]")


def make_scenario(source: str | Path, name: str, description: Optional[str] = None) -> Scenario:
    """A run folder's scenario, or an overhead calibration TOML's circle."""
    source = Path(source)
    text = description or f"rebuilt from {source.name}"
    if source.is_dir():
        return from_run(source, name, text)
    if source.suffix == ".toml":
        return from_circle(source, name, text)
    raise ValueError(f"{source}: expected a run folder or an overhead calibration .toml")
