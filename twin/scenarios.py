"""The report's tests (Section VI, Fig. 5) and a baseline, as data.

Two kinds: the invented ones below (``INVENTED``), and those rebuilt from the 2019 runs, read
from ``twin/scenario_data/`` (``twin.scenario_file``; written by ``twin make-scenario``).

A scenario is where the two cars start, the leader's program (a list of segments of
mean speed and turn radius, reached by pulsing the toy's binary controls) and when the
black sheet is held up. The filter on or off is not part of a scenario: it is the
controller's ``tracker.enabled`` (``twin run --no-kalman``). Leader speeds stay below
the follower's 0.52 m/s top speed (Section III) so that it can keep up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional

from twin.pose import LeaderCommand, Pose2D

if TYPE_CHECKING:
    from twin.faults import FaultConfig
    from twin.leader_path import LeaderPath
    from twin.world import WorldOptions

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
    """(from, to) times when the black sheet hides the ball."""
    world: Optional[WorldOptions] = None
    """The scene besides the cars and the room; the default ``WorldOptions()`` when None (built only
    when the scenario runs, so listing the scenarios compiles nothing)."""
    leader_path: Optional[LeaderPath] = None
    """A recorded path the truck follows instead of ``segments`` (a re-enacted run's)."""
    start: Optional[Pose2D] = None
    """Where the follower starts; None: behind the leader (``follower_start``)."""
    faults: Optional[FaultConfig] = None
    """What goes wrong in this test (``twin.faults``); a run's own faults take its place."""
    source: Optional[str] = None
    """Where a data scenario's numbers came from (a recorded run, an overhead calibration); None: invented."""

    @property
    def follower_start(self) -> Pose2D:
        """``start``, or behind the leader, facing it, the ball START_RANGE_M ahead of the camera."""
        if self.start is not None:
            return self.start
        from twin.world import camera_and_ball_offsets_m  # read from the models when a run starts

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
        return any(start <= t_s < end for start, end in self.sheet_raised_s)


INVENTED: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            name="circle",
            description="30 s circle: the leader circles left (radius 1.1 m) past the bright window",
            duration_s=30.0,
            leader_start=Pose2D(0.3, -1.1, 0.0),
            segments=(Segment(30.0, 0.28, 1.1),),
        ),
        Scenario(
            name="left-turn",
            description="the leader drives ahead, then U-turns left, tight and fast, out of the field of view",
            duration_s=10.0,
            leader_start=Pose2D(-1.2, -0.9, 0.0),
            segments=(Segment(3.5, 0.4), Segment(1.6, 0.45, 0.21), Segment(4.9, 0.35)),
        ),
        Scenario(
            name="sporadic-obscuration",
            description="straight towards the window; a black sheet hides the ball for about a second now and then",
            duration_s=9.0,
            leader_start=Pose2D(-1.7, 0.6, 0.0),
            segments=(Segment(9.0, 0.25),),
            sheet_raised_s=((2.0, 3.0), (4.5, 5.4), (6.8, 7.8)),
        ),
        Scenario(
            name="straight",
            description="baseline: straight away from the window at 0.3 m/s",
            duration_s=10.0,
            leader_start=Pose2D(1.2, -1.0, 180.0),
            segments=(Segment(10.0, 0.3),),
        ),
    )
}


def _with_data_scenarios() -> dict[str, Scenario]:
    """The invented scenarios, then the 2019 runs' from ``twin/scenario_data/`` (``twin.scenario_file``)."""
    from twin.scenario_file import SCENARIO_DIR, data_scenarios

    scenarios = dict(INVENTED)
    for scenario in data_scenarios():
        if scenario.name in scenarios:
            raise ValueError(f"{SCENARIO_DIR}: two scenarios are named {scenario.name!r}")
        scenarios[scenario.name] = scenario
    return scenarios


SCENARIOS: dict[str, Scenario] = _with_data_scenarios()
"""Every scenario by name: the invented ones above and the data files' (``left-turn-2019``, ...)."""


def get_scenario(name: str) -> Scenario:
    """The named scenario; ``ValueError`` lists the known ones."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}") from None
