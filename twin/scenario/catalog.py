"""The report's tests (Section VI, Fig. 5) and a baseline, as data, and every scenario by name.

The invented ones below (``INVENTED``), those rebuilt from the 2019 runs, read from
``twin/scenario/scenario_data/``, and the user's, read from ``scenario_files.user_scenario_dir()``
(``twin.scenario.scenario_files``; both written by ``twin make-scenario``).
Leader speeds stay below the follower's top speed (Section III) so that it can keep up.
"""
from __future__ import annotations

import sys

from twin.scenario.scenario_files import SCENARIO_DIR, folder_scenarios, read_scenario, user_scenario_dir
from twin.scenario.scenario_types import Scenario, Segment
from twin.sim.pose import Pose2D

SHEET_SPEED_2019_MPS = 0.38
"""The sheet's edge across the line of sight, m/s, fitted to the 2019 obscuration run (``twin reenact
data/real_runs/sporadicObscurationNoKalman``, ``--sheet-speed auto``, 2026-12-24: 0.378, 0.378-0.400 as good, on the
mask areas of the 16 frames next to its two sheet spans, ``calibration.runs.sheet_fit``; the far ball's three
sub-threshold spans keep the instant stand-in). It times the partial covers at the logged frame times, with the ball
hidden from each span's first frame."""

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
            sheet_speed_mps=SHEET_SPEED_2019_MPS,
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
    """The invented scenarios, the 2019 runs' from ``twin/scenario/scenario_data/``, then the user's
    (``twin.scenario.scenario_files``); a file that cannot be read, or that reuses a name, is skipped with one
    warning naming it."""
    scenarios = dict(INVENTED)
    for folder in (SCENARIO_DIR, user_scenario_dir()):
        found, problems = folder_scenarios(folder)
        for scenario in found:
            if scenario.name in scenarios:
                problems.append(f"{folder / scenario.name}.toml: a scenario named {scenario.name!r} exists already; "
                                "skipped")
            else:
                scenarios[scenario.name] = scenario
        for problem in problems:  # once per process: the catalog is built once, when it is first imported
            print(f"twin: warning: {problem}", file=sys.stderr)
    return scenarios


SCENARIOS: dict[str, Scenario] = _with_data_scenarios()
"""Every scenario by name: the invented ones above, the data files' (``left-turn-2019``, ...) and the user's."""


def get_scenario(name: str) -> Scenario:
    """The named scenario, or the scenario file ``name`` (``PATH.toml``); ``ValueError`` lists the known ones."""
    if isinstance(name, str) and name.endswith(".toml"):
        return read_scenario(name)
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}, "
                         "or give a scenario file (PATH.toml)") from None
