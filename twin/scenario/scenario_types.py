"""A scenario as data: where the cars start, the leader's program of segments, the sheet's schedule.

A scenario is where the two cars start, the leader's program (a list of segments of
mean speed and turn radius, reached by pulsing the toy's binary controls) and when the
black sheet is held up. The filter on or off is not part of a scenario: it is the
controller's ``tracker.enabled`` (``twin run --no-kalman``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional

from twin.sim.pose import LeaderCommand, Pose2D

if TYPE_CHECKING:
    from twin.scenario.faults import FaultConfig
    from twin.sim.leader_path_file import LeaderPath
    from twin.sim.world import WorldOptions

START_RANGE_M = 0.75
"""Camera-to-ball range at the start (the filter assumes 1 m, Section V step 6)."""


@dataclass(frozen=True)
class Segment:
    """A stretch of the leader's program."""

    duration_s: float
    speed_mps: float = 0.0
    turn_radius_m: float = math.inf
    """Positive to the left, ``inf`` straight."""

    @property
    def command(self) -> LeaderCommand:
        return LeaderCommand(self.speed_mps, self.turn_radius_m)


@dataclass(frozen=True)
class Scenario:
    """One test: start poses, the leader's program, the sheet's schedule."""

    name: str
    description: str
    duration_s: float
    leader_start: Pose2D
    segments: tuple[Segment, ...]
    sheet_raised_s: tuple[tuple[float, float], ...] = ()
    """(from, to) times when the black sheet hides the ball (a moving one: all of it at ``from``, none at ``to``)."""
    sheet_speed_mps: Optional[float] = None
    """How fast the sheet's edge slides across the line of sight, m/s (``sheet_edge_m``); None: it is up or down
    in an instant, at the spans' ends."""
    world: Optional[WorldOptions] = None
    """The scene besides the cars and the room; the default ``WorldOptions()`` when None (built only
    when the scenario runs, so listing the scenarios compiles nothing)."""
    leader_path: Optional[LeaderPath] = None
    """A recorded path the truck follows instead of ``segments`` (a re-enacted run's)."""
    start: Optional[Pose2D] = None
    """Where the follower starts; None: behind the leader (``follower_start``)."""
    faults: Optional[FaultConfig] = None
    """What goes wrong in this test (``twin.scenario.faults``); a run's own faults take its place."""
    source: Optional[str] = None
    """Where a data scenario's numbers came from (a recorded run, an overhead calibration); None: invented."""

    def __post_init__(self) -> None:
        if self.sheet_speed_mps is not None:
            check_sheet_speed_mps(self.sheet_speed_mps)

    @property
    def follower_start(self) -> Pose2D:
        """``start``, or behind the leader, facing it, the ball START_RANGE_M ahead of the camera."""
        if self.start is not None:
            return self.start
        from twin.sim.world import camera_and_ball_offsets_m  # read from the models when a run starts

        camera_ahead_m, ball_behind_m = camera_and_ball_offsets_m()
        yaw = math.radians(self.leader_start.yaw_deg)
        back = START_RANGE_M + camera_ahead_m + ball_behind_m
        return Pose2D(self.leader_start.x_m - back * math.cos(yaw),
                      self.leader_start.y_m - back * math.sin(yaw), self.leader_start.yaw_deg)

    def command_at(self, t_s: float) -> LeaderCommand:
        """The leader's command at ``t_s`` (stopped after the last segment)."""
        for segment in self.segments:
            if t_s < segment.duration_s:
                return segment.command
            t_s -= segment.duration_s
        return LeaderCommand()

    def sheet_raised(self, t_s: float) -> bool:
        """Whether ``t_s`` is inside one of the sheet's spans (the whole of its time up, for an instant sheet)."""
        return any(start <= t_s < end for start, end in self.sheet_raised_s)

    def sheet_edge_m(self, t_s: float, reach_m: float, half_width_m: float) -> Optional[float]:
        """The moving sheet's leading edge at ``t_s``, across the line of sight (m, towards the side it comes
        from; ``twin.sim.physics.TwinPhysics.hold_sheet``), or None while it hides no part of the ball.

        The ball's silhouette spans ``-reach_m`` to ``+reach_m`` there. For each span the edge slides in at
        ``sheet_speed_mps``, hides the whole ball at the span's start (``-reach_m``), stops with the sheet
        centred (``-half_width_m``), and slides back out to clear the ball at the span's end (or one crossing
        after its start, for a span shorter than a crossing: the ball is hidden at every span's start).
        """
        speed = self.sheet_speed_mps
        if speed is None:
            raise ValueError(f"{self.name}: the sheet has no speed (it rises in an instant: sheet_raised)")
        edge = math.inf
        for start, end in self.sheet_raised_s:
            clear_s = max(end, start + 2.0 * reach_m / speed)
            edge = min(edge, max(-half_width_m, -reach_m + speed * (start - t_s), reach_m - speed * (clear_s - t_s)))
        return edge if edge < reach_m else None


MAX_SHEET_SPEED_MPS = 20.0
"""The fastest sheet a scenario takes (a hand flicks a sheet at a few m/s; faster is the instant sheet)."""


def check_sheet_speed_mps(value: object, where: str = "sheet_speed_mps") -> float:
    """``value`` as a sheet speed, m/s: a number in (0, ``MAX_SHEET_SPEED_MPS``]; else a one-line ValueError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < value <= MAX_SHEET_SPEED_MPS:
        raise ValueError(f"{where}: expected a speed in (0, {MAX_SHEET_SPEED_MPS:g}] m/s, got {str(value)[:40]!r}")
    return float(value)
