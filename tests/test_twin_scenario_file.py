"""twin/scenario/scenario_files.py and twin/scenario/scenario_data: the 2019 runs' scenarios as data files."""
import math

import numpy as np
import pytest

from calibration.runs.scenario_make import from_circle, from_run
from cli import main
from tests.conftest import REPO
from twin.run import RunConfig, run
from twin.scenario.catalog import INVENTED, SCENARIOS, get_scenario
from twin.scenario.scenario_files import SCENARIO_DIR, read_scenario, write_scenario

RUNS_2019 = {"left-turn-2019": "leftTurnKalman", "sporadic-obscuration-2019": "sporadicObscurationNoKalman"}


def test_the_2019_scenarios_are_listed_beside_the_invented_ones(capsys):
    assert set(INVENTED) == {"circle", "left-turn", "sporadic-obscuration", "straight"}
    assert {"circle-2019", "left-turn-2019", "sporadic-obscuration-2019"} <= set(SCENARIOS)
    assert main(["list"]) == 0
    assert "left-turn-2019" in capsys.readouterr().out
    for name in RUNS_2019:
        scenario = get_scenario(name)
        assert scenario.source.startswith(f"run {RUNS_2019[name]}, the logged range x 1.") and scenario.segments == ()
        assert scenario.source.endswith(" (frames)")  # the range scale measured on the run's frames
        path = scenario.leader_path
        assert scenario.duration_s == path.t_s[-1] and tuple(scenario.leader_start) == path.pose_at(0.0)


def test_the_circle_is_the_overhead_videos():
    circle = get_scenario("circle-2019")
    (segment,) = circle.segments
    # data/overhead/30sCircle.toml: 1.185 m, 0.409 m/s, counter-clockwise (positive radius: to the left)
    assert (segment.duration_s, segment.speed_mps, segment.turn_radius_m) == (30.0, 0.409, 1.185)
    # the invented circle's centre (0.3, 0.0): the truck starts below it heading +x, counter-clockwise
    assert tuple(circle.leader_start) == pytest.approx((0.3, -1.185, 0.0))


def test_the_obscurations_sheet_is_the_logs_blind_spans_inside_the_image():
    spans = get_scenario("sporadic-obscuration-2019").sheet_raised_s
    assert len(spans) == 5 and spans[0] == (1.59, 2.2)  # the log: lost at 1.59 s, seen again at 2.20 s
    assert get_scenario("left-turn-2019").sheet_raised_s == ()  # the truck left the view: no sheet


PATH_TOLERANCES = {"t_s": 1e-9, "x_m": 1e-5, "y_m": 1e-5, "yaw_deg": 1e-3, "seen": 0}
"""Regenerated path against the shipped one, in the path's own units: 10 um and a milli-degree. Another
numpy or SciPy moves the rebuilt path by about 2e-7 m, 50 times less; a millimetre is 100 times more.
The log's times are copied, so they match to the last digit."""


def test_regenerating_from_the_runs_gives_the_shipped_files(real_runs, tmp_path):
    """`make scenarios` (twin make-scenario) from data/ writes what twin/scenario/scenario_data holds."""
    for name, run_name in RUNS_2019.items():
        shipped = get_scenario(name)
        again = from_run(real_runs / run_name, name, shipped.description)
        back = read_scenario(write_scenario(again, tmp_path, "test"))
        assert (back.sheet_raised_s, back.start, back.duration_s, back.source) == (
            shipped.sheet_raised_s, shipped.start, shipped.duration_s, shipped.source)
        for column, atol in PATH_TOLERANCES.items():
            assert np.allclose(getattr(back.leader_path, column), getattr(shipped.leader_path, column),
                               atol=atol, rtol=0), f"{name}.{column}: run `make scenarios` after changing the model"
    circle = from_circle(REPO / "data" / "overhead" / "30sCircle.toml", "circle-2019", "x")
    assert circle.segments == get_scenario("circle-2019").segments


def test_a_scenario_file_round_trips_and_bad_files_are_one_line(tmp_path):
    scenario = get_scenario("sporadic-obscuration-2019")
    back = read_scenario(write_scenario(scenario, tmp_path, "a header\nof two lines"))
    assert back.sheet_raised_s == scenario.sheet_raised_s and back.start == scenario.start
    assert back.leader_path.x_m.tolist() == scenario.leader_path.x_m.tolist()  # repr floats: exact
    straight = read_scenario(write_scenario(get_scenario("straight"), tmp_path, "x"))
    assert (straight.segments[0].turn_radius_m == math.inf
            and straight.leader_start == get_scenario("straight").leader_start)
    good = (SCENARIO_DIR / "circle-2019.toml").read_text()
    for change, message in ((("duration_s = 30.0", "duration_s = -1.0"),
                             "duration_s: must be in (0, 3600] s, got -1.0"),
                            (("speed_mps = 0.409", "speed_mps = nan"), "expected a finite number"),
                            (("name =", "nom = 1\nname ="), "unknown key(s) nom"),
                            (("[leader_start]", 'leader_path = "none.csv"\n[leader_start]'), "not both")):
        bad = tmp_path / "bad.toml"
        bad.write_text(good.replace(*change))
        with pytest.raises(ValueError, match=r"bad\.toml") as err:
            read_scenario(bad)
        assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("name", ["left-turn-2019", "sporadic-obscuration-2019", "circle-2019"])
def test_each_2019_scenario_runs(name):
    summary = run(RunConfig(get_scenario(name), duration_s=1.5)).summary  # before the first sheet (1.59 s)
    assert summary["scenario"] == name and summary["frames"] >= 12
    assert summary["visible_fraction"] >= 0.9  # the truck starts in view, 0.6-0.9 m ahead
    assert 0.4 < summary["mean_range_m"] < 1.1


def test_the_report_and_the_claims_spec_run_the_2019_scenarios():
    from twin.sweep.spec import load_spec
    from twin.viz.report import REPORT_FIGURES  # the report's run: tests/test_twin_render.py

    figures = {f.file: {t.scenario for t in f.tests} for f in REPORT_FIGURES}
    assert figures["fig5_2019.png"] == {"circle-2019", "left-turn-2019", "sporadic-obscuration-2019"}
    assert figures["fig5.png"] == {"circle", "left-turn", "sporadic-obscuration"}  # the invented ones stay
    spec = load_spec(REPO / "sweeps" / "fig5_claims_2019.toml")
    assert {c.axes["scenario"] for c in spec.cells} == figures["fig5_2019.png"] and len(spec.cells) == 100
    assert len(spec.claims["claim"]) == 4


def test_make_scenario_writes_a_scenario_twin_run_reads(real_runs, tmp_path, capsys):
    run_dir = str(real_runs / "sporadicObscurationNoKalman")
    assert main(["make-scenario", run_dir, "--name", "my-run", "--out", str(tmp_path)]) == 0
    assert "my-run: 7.02 s, truck path of 81 rows, 5 sheet span(s)" in capsys.readouterr().out
    mine = read_scenario(tmp_path / "my-run.toml")
    assert ((tmp_path / "my-run.leader_path.csv").is_file()
            and mine.description == "rebuilt from sporadicObscurationNoKalman")
    assert mine.sheet_raised_s == get_scenario("sporadic-obscuration-2019").sheet_raised_s
    for argv, message in ((["README.md", "--name", "x"], "expected a run folder or an overhead calibration .toml"),
                          ([run_dir, "--name", "a/b"], "--name 'a/b': expected lower-case"),
                          ([str(REPO / "data" / "overhead" / "leftTurnKalman.toml"), "--name", "x",
                            "--out", str(tmp_path)], "expected a [circle.truck] table"),
                          ([run_dir, "--name", "circle", "--out", str(tmp_path)], "(an invented one)"),
                          ([run_dir, "--name", "circle-2019", "--out", str(tmp_path)], "exists already (in ")):
        assert main(["make-scenario", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err
