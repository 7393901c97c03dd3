"""The report's tests (Section VI, Fig. 5) and a baseline, as data, and every scenario by name.

Two kinds: the invented ones below (``INVENTED``), and those rebuilt from the 2019 runs, read
from ``twin/scenario/scenario_data/`` (``twin.scenario.scenario_files``; written by ``twin make-scenario``).
Leader speeds stay below the follower's top speed (Section III) so that it can keep up.
"""
from __future__ import annotations

from twin.scenario.scenario_files import SCENARIO_DIR, data_scenarios
from twin.scenario.scenario_types import Scenario, Segment
from twin.sim.pose import Pose2D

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
    """The invented scenarios, then the 2019 runs' from ``twin/scenario/scenario_data/`` (``twin.scenario.scenario_files``)."""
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
