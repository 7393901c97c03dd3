"""twin/run.py and twin/cli.py: the closed loop behaves as the report's Fig. 5, reproducibly, with clean errors."""
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from controller.params import preset
from controller.runlog import load_run
from controller.telemetry import COLUMNS, read_telemetry
from tests.conftest import REPO
from twin.cli import main
from twin.run import TRUTH_COLUMNS, RunConfig, run
from twin.scenarios import SCENARIOS, get_scenario

PAPER = preset("paper")
R_D = PAPER.steering.desired_range_m
SUMMARY_KEYS = {"mean_range_m", "rms_range_error_m", "rms_angle_deg", "visible_fraction", "longest_blind_s",
                "lost_at_end", "kf_rms_range_error_m", "kf_rms_angle_error_deg", "wall_s", "realtime_factor"}


def _params(kalman: bool):
    return dataclasses.replace(PAPER, tracker=dataclasses.replace(PAPER.tracker, enabled=kalman))


def _summary(name: str, kalman: bool, **kw) -> dict:
    return run(RunConfig(get_scenario(name), _params(kalman), **kw)).summary


def test_same_seed_same_telemetry_bytes(tmp_path):
    config = RunConfig(get_scenario("straight"), PAPER, seed=5, duration_s=3.0)
    run(config, tmp_path / "a")
    run(config, tmp_path / "b")
    run(dataclasses.replace(config, seed=6), tmp_path / "c")
    a, b, c = ((tmp_path / x / "telemetry.csv").read_bytes() for x in "abc")
    assert a == b
    assert a != c


def test_run_writes_telemetry_summary_and_frames(tmp_path):
    result = run(RunConfig(get_scenario("straight"), PAPER, duration_s=2.0, save_frames=True), tmp_path)
    cols = read_telemetry(tmp_path / "telemetry.csv")
    assert tuple(cols) == COLUMNS + TRUTH_COLUMNS
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary) and summary["frames"] == len(cols["t_s"]) > 15
    recorded = load_run(tmp_path)  # the layout of the shared real runs, for controller.replay
    assert recorded.camera.shape == (len(cols["t_s"]), 60, 80, 3)
    assert np.array_equal(recorded.log["frame"], np.arange(len(cols["t_s"])))
    assert result.frames is not None and np.array_equal(result.frames, recorded.camera)
    assert np.all(np.diff(cols["t_s"]) > 0) and cols["t_s"][-1] <= 2.0


def test_every_scenario_keeps_its_leader_within_the_followers_speed():
    for scenario in SCENARIOS.values():
        assert max(abs(s.speed_mps) for s in scenario.segments) < 0.52  # Section III top speed


@pytest.fixture(scope="module")
def circle() -> dict:
    return _summary("circle", kalman=True)


def test_circle_with_the_filter_keeps_the_leader_in_view(circle):
    assert circle["visible_fraction"] >= 0.9
    assert not circle["lost_at_end"]


def test_circle_range_sits_above_r_d_from_the_followers_lag(circle):
    assert R_D + 0.1 < circle["mean_range_m"] < R_D + 0.45  # the report saw about 0.7 m for r_d = 0.45


SEEDS = range(12)


@pytest.mark.parametrize("name", ["paper", "flown2019"])
def test_left_turn_the_filter_finds_the_leader_again_the_raw_law_never(name):
    # Whether a coasting follower meets the truck again after the U-turn hangs on small details
    # (the inner wheels' duty sits near the dead band), so the claim is counted over seeds:
    # measured 4 of 12 with the filter for both (paper: seeds 5, 6, 9, 11; flown2019: 1, 2, 4, 7),
    # 0 of 12 without. A 2.4 % change of the motor constants moved paper's count from 9 to 4.
    base = preset(name)
    runs = {}
    for kalman in (True, False):
        params = dataclasses.replace(base, tracker=dataclasses.replace(base.tracker, enabled=kalman))
        runs[kalman] = [run(RunConfig(get_scenario("left-turn"), params, seed=s)).summary for s in SEEDS]
    assert all(s["longest_blind_s"] >= 0.5 for s in runs[True])          # the truck did leave the view
    assert sum(not s["lost_at_end"] for s in runs[True]) >= 3
    assert all(s["lost_at_end"] and s["longest_blind_s"] >= 2.0 for s in runs[False])


def test_sporadic_obscuration_the_filter_stays_nearer_r_d():
    with_filter = _summary("sporadic-obscuration", kalman=True)
    without = _summary("sporadic-obscuration", kalman=False)
    assert with_filter["visible_fraction"] < 0.8 and without["visible_fraction"] < 0.8  # the sheet hid the ball
    assert with_filter["rms_range_error_m"] < without["rms_range_error_m"]
    assert abs(with_filter["mean_range_m"] - R_D) < abs(without["mean_range_m"] - R_D)


def test_cli_runs_and_prints_one_line(tmp_path, capsys):
    assert main(["run", "straight", "--duration", "2", "--seed", "1", "--camera-hz", "15",
                 "--out", str(tmp_path), "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("straight (filter on): mean range") and "x)" in lines[0]
    assert (tmp_path / "telemetry.csv").is_file() and (tmp_path / "summary.json").is_file()
    assert main(["list"]) == 0
    assert set(capsys.readouterr().out.split()) >= set(SCENARIOS)


@pytest.mark.parametrize("argv,message", [
    (["run", "figure-eight"], "unknown scenario 'figure-eight'; choose one of circle"),
    (["run", "straight", "--preset", "fast"], "unknown preset 'fast'"),
    (["run", "straight", "--camera-hz", "100"], "rate_hz: must be in [1, 30]"),
    (["run", "straight", "--duration", "-1"], "duration_s: must be > 0"),
])
def test_cli_errors_are_one_line_and_exit_2(argv, message, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("twin: ") and message in err and "Traceback" not in err


def test_cli_bad_params_file_names_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[steering]\ndesired_range_m = -1\n")
    assert main(["run", "straight", "--params", str(bad), "--out", str(tmp_path), "--quiet"]) == 2
    assert "steering.desired_range_m" in capsys.readouterr().err


def test_cli_without_opengl_says_what_to_install(tmp_path):
    env = dict(os.environ, MUJOCO_GL="disable")
    out = subprocess.run([sys.executable, "-m", "twin.cli", "run", "straight", "--duration", "1",
                          "--out", str(tmp_path)], cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "apt-get install" in out.stderr and "Traceback" not in out.stderr
