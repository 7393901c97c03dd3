"""Open-loop motion of the follower under fixed duties: the stopwatch experiments of Section III."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.sim.physics import Pose2D, TwinPhysics
from twin.sim.pose import ORIGIN

STILL_MPS, STILL_DPS = 0.005, 0.5
"""Slower than this, in speed and in yaw rate, a car stands still (Section III's "no motion" below the
dead band, as ``twin drive`` and the calibration judge it)."""
SETTLE_S = 1.0
"""From rest to steady motion, before the stopwatch starts: the wheels spin up in about 0.3 s, a spin
settles within 1 s (``twin drive``, the calibration's runs)."""


@dataclass(frozen=True)
class Motion:
    """Steady open-loop motion of the follower under fixed duties (Section III's measurements)."""

    speed_mps: float
    """Speed of the chassis' centre over the measuring window."""
    yaw_rate_dps: float
    """Mean yaw rate, counter-clockwise positive."""
    bumped: bool = False
    """The bumper was found touching a wall or the furniture (checked at the start and end of each
    twentieth of the window): the numbers are not free motion."""

    @property
    def turn_radius_m(self) -> float:
        """Radius of the centre's path, positive turning left (counter-clockwise), ``inf`` straight."""
        yaw_rate = math.radians(self.yaw_rate_dps)
        return math.inf if abs(yaw_rate) < 1e-9 else self.speed_mps / yaw_rate


def measure_motion(physics: TwinPhysics, duty_left: float, duty_right: float,
                   *, settle_s: float = SETTLE_S, measure_s: float = 2.0, start: Pose2D = ORIGIN) -> Motion:
    """Start from rest at ``start``, hold the duties, and measure after ``settle_s`` for ``measure_s``."""
    physics.reset()
    physics.place_leader(Pose2D(-2.5, -2.0, 0.0))
    physics.place_follower(start)
    physics.set_command_latency(0.0)
    physics.set_duties(duty_left, duty_right)
    dt = physics.model.opt.timestep
    physics.advance(round(settle_s / dt))
    bumped = physics.follower_bumped()
    first, yaws, path_m = physics.follower_pose(), [], 0.0
    previous = first
    chunks = 20
    chunk_steps = max(1, round(measure_s / dt / chunks))
    measured_s = chunks * chunk_steps * dt  # what was simulated, not what was asked for
    for _ in range(chunks):
        physics.advance(chunk_steps)
        pose = physics.follower_pose()
        path_m += math.hypot(pose.x_m - previous.x_m, pose.y_m - previous.y_m)
        yaws.append(pose.yaw_deg)
        bumped = bumped or physics.follower_bumped()
        previous = pose
    turned_deg = float(np.rad2deg(np.unwrap(np.deg2rad([first.yaw_deg] + yaws)))[-1] - first.yaw_deg)
    return Motion(path_m / measured_s, turned_deg / measured_s, bumped)
