"""Plain values of the floor: a pose and the leader's command, importable without MuJoCo.

``twin.scenario.catalog`` builds its data from these, so ``twin list`` and ``twin --help`` load no
physics; ``twin.sim.physics``, ``twin.sim.leader`` and ``twin.sim.fixed_duty_motion`` use the same classes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


class Pose2D(NamedTuple):
    """A pose on the floor: position and heading (counter-clockwise from +x)."""

    x_m: float
    y_m: float
    yaw_deg: float


MAX_LATENCY_S = 1.0
"""Longest command latency ``TwinPhysics.set_command_latency`` accepts
(a plain value: ``twin.scenario.faults`` checks it too)."""

ORIGIN = Pose2D(0.0, 0.0, 0.0)
"""Where ``measure_motion`` starts by default: 1.9 m of floor ahead before the sofa."""


@dataclass(frozen=True)
class LeaderCommand:
    """What the person at the truck's remote is doing: a mean speed and a turn."""

    speed_mps: float = 0.0
    """Mean speed reached by pulsing the binary throttle (negative: reverse)."""
    turn_radius_m: float = math.inf
    """Radius of the path, positive to the left, ``inf`` straight; reached by pulsing the binary steering."""
