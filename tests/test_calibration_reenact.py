"""calibration/runs/reenact.py and `twin reenact`: a run re-enacted in closed loop, against its own log."""
import contextlib
import dataclasses
import json

import numpy as np
import pytest

from calibration.runs.ball_disc import RangeScale
from calibration.runs.reenact import obscured_spans, reenact
from cli import main
from controller.params import preset
from twin.run import RunConfig
from twin.scenario.catalog import get_scenario
from twin.viz.run_outputs import run_and_write


def test_only_a_ball_lost_inside_the_image_was_hidden():
    perception = preset("flown2019").perception  # the image spans -29.2 to +20.3 deg (Eq. 13)
    t = np.arange(10) * 0.1
    visible = np.array([1, 1, 0, 0, 1, 1, 0, 0, 1, 0], bool)
    angle = np.array([0.0, 2.0, 0, 0, -20.0, -27.0, 0, 0, 3.0, 0])
    # lost at +2 deg: hidden (the sheet); lost at -27 deg, 2 deg from the left edge: it left the view;
    # the last span starts at +3 deg and lasts to the last frame
    assert obscured_spans(t, visible, angle, perception) == ((0.2, pytest.approx(0.4)), (0.9, pytest.approx(0.9)))


def test_a_params_file_is_read_once_on_top_of_its_preset_line_else_of_the_runs_default(real_runs, tmp_path,
                                                                                     monkeypatch):
    import controller.tomlfile
    from calibration.runs.reenact import _settings
    from controller.runlog import load_run

    read, reads = controller.tomlfile.read_text_file, []
    monkeypatch.setattr(controller.tomlfile, "read_text_file", lambda path, *a: reads.append(path) or read(path, *a))
    run = load_run(real_runs / "sporadicObscurationNoKalman")
    given = tmp_path / "mine.toml"
    given.write_text("[steering]\ndesired_range_m = 0.35\n[twin]\ntyre_friction = 0.8\n")
    params, source, physics = _settings(run, str(given), None)
    assert reads == [given] and physics.tyre_friction == 0.8
    flown = preset("flown2019")  # a file without a preset line is on top of the 2019 car's preset
    assert params == dataclasses.replace(flown, steering=dataclasses.replace(flown.steering, desired_range_m=0.35)
                                         ).with_kalman(False)  # the log says the filter was off
    assert source == f"{given} (--params) on preset flown2019 (the default)"
    given.write_text('preset = "paper"\n')  # no [twin] table: the model's physics (fitted to the 2019 runs too)
    params, source, physics = _settings(run, str(given), "flown2019")
    assert params == preset("paper").with_kalman(False) and physics is None


def test_a_twin_run_re_enacted_is_itself_byte_for_byte(tmp_path):
    config = RunConfig(get_scenario("sporadic-obscuration"), seed=3, duration_s=5.0, preset_name="paper")
    run_and_write(config, tmp_path / "run", plot=False)
    reenactment, compared = reenact(tmp_path / "run", tmp_path / "re")
    assert reenactment.path_source == "truth"
    assert ((tmp_path / "re" / "twin" / "telemetry.csv").read_bytes()
            == (tmp_path / "run" / "telemetry.csv").read_bytes())
    summary = json.loads((tmp_path / "re" / "reenact.json").read_text())
    assert summary["visibility_agreement"] == 1.0 and summary["rms_range_m"] == 0.0 and summary["rms_duty_left"] == 0.0
    assert len(summary["real_blind_spans"]) >= 1 and summary["real_blind_spans"] == summary["twin_blind_spans"]


def test_the_2019_left_turn_re_enacted_from_its_log(real_runs, tmp_path, capsys):
    out = tmp_path / "ltk"
    assert main(["reenact", str(real_runs / "leftTurnKalman"), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "filter on" in printed and "truck path from the log" in printed
    assert "ball placed at the logged range x 1.20" in printed and "65 of the run's frames" in printed
    summary = json.loads((out / "reenact.json").read_text())
    assert summary["range_scale_source"] == "frames" and 1.10 <= summary["range_scale"] <= 1.22
    assert summary["leader_path"] == "log" and summary["sheet_raised_s"] == []  # the truck left the view: no sheet
    assert summary["frames"] == 91 and summary["real_blind_spans"][0][0] == 4.33
    # measured 2026-12-15 (the model fitted to the runs, the textured room, the exposure's ceiling): 96.7 %;
    # the twin goes blind at 4.58 s for 2.02 s (real 4.33 s for 2.38 s); range RMS 0.050 m with the ball at
    # 1.205 x the logged range (0.130 m at 1.0), duty RMS 0.024 / 0.017
    assert summary["visibility_agreement"] >= 0.95
    assert summary["rms_range_m"] <= 0.10
    assert len(summary["twin_blind_spans"]) == 1  # and finds it again
    assert (abs(summary["first_blind_start_difference_s"]) <= 0.5
            and abs(summary["first_blind_length_difference_s"]) <= 0.5)
    assert summary["rms_duty_left"] <= 0.15 and summary["rms_duty_right"] <= 0.15
    assert abs(summary["twin_final_range_m"] - summary["real_final_range_m"]) < 0.1
    path = (out / "leader_path.csv").read_text().splitlines()
    assert path[0] == "t_s,x_m,y_m,yaw_deg,source" and len(path) == 92
    assert sum(line.endswith(",filled") for line in path) == 23  # the 23 blind frames
    assert (out / "compare.png").stat().st_size > 10_000 and (out / "twin" / "telemetry.csv").is_file()


def test_the_range_scale_given_places_the_ball_at_that_multiple_of_the_logged_range(real_runs):
    from calibration.runs.reenact import ball_ahead_m, prepare
    ltk = real_runs / "leftTurnKalman"
    as_logged, drive = prepare(ltk, range_scale_given=1.0)
    scaled, _ = prepare(ltk, range_scale_given=1.2)
    assert scaled.range_scale.source == "given" and scaled.range_scale.scale == 1.2
    first = np.flatnonzero(as_logged.scenario.leader_path.seen)[0]
    ahead = ball_ahead_m()
    def ball_range(path):  # the smoothed ball's distance from the camera at the first sighting
        x, y, yaw = path.x_m[first], path.y_m[first], np.radians(path.yaw_deg[first])
        return np.hypot(x + ahead * np.cos(yaw) - drive.camera_x_m[first],
                        y + ahead * np.sin(yaw) - drive.camera_y_m[first])
    assert (ball_range(scaled.scenario.leader_path) / ball_range(as_logged.scenario.leader_path)
            == pytest.approx(1.2, rel=0.03))
    with pytest.raises(ValueError, match="range scale: must be in"):
        prepare(ltk, range_scale_given=0.0)
    with pytest.raises(ValueError, match="only a truck path rebuilt from the log"):
        prepare(ltk, range_scale_given=1.0, leader_path_csv="given.csv")


def test_with_a_pair_lag_the_truck_path_and_the_sheet_are_keyed_at_the_capture_times(real_runs):
    from calibration.runs.reenact import prepare
    from calibration.runs.replay_duties import increasing_times_s
    from twin.sim.onboard_camera import paired_capture_times

    run = real_runs / "sporadicObscurationNoKalman"
    logged, _ = prepare(run)
    lagged, _ = prepare(run, pair_lag_s=0.05)
    t = np.asarray(logged.frame_times_s)
    assert logged.camera.pair_lag_s == 0.0 and lagged.camera.pair_lag_s == 0.05
    assert np.array_equal(logged.scenario.leader_path.t_s, t)  # a 2019 log: no lag unless asked
    capture = increasing_times_s(paired_capture_times(t, 0.05))
    assert np.sum(capture < t) >= 20  # the 2019 frames come in pairs: about every second one is older
    assert np.array_equal(lagged.scenario.leader_path.t_s, capture) and np.array_equal(lagged.capture_times_s, capture)
    # each span runs from its first blind frame's capture to the first seen frame's capture
    visible = np.asarray(logged.run.log["visible"], bool)
    for (start, end), (start0, end0) in zip(lagged.scenario.sheet_raised_s, logged.scenario.sheet_raised_s):
        first, after = np.flatnonzero(t == start0)[0], np.flatnonzero(t == end0)[0]
        assert (start, end) == (capture[first], capture[after]) and not visible[first] and visible[after]


def test_the_2019_obscuration_gets_the_sheet_over_its_blind_spans(real_runs, tmp_path):
    reenactment, compared = reenact(real_runs / "sporadicObscurationNoKalman", tmp_path / "sp")
    assert not reenactment.params.tracker.enabled  # the log says the filter was off
    assert len(reenactment.scenario.sheet_raised_s) == len(compared.real_blind) == 5
    assert compared.visibility_agreement >= 0.9


@pytest.mark.parametrize("argv, message", [
    (["reenact", "{tmp}/nowhere"], "no such run folder"),
    (["reenact", "{runs}/leftTurnKalman", "--seed", "-1"], "--seed"),
    (["reenact", "{runs}/leftTurnKalman", "--leader-path", "{tmp}/none.csv", "--out", "{tmp}/o"], "none.csv"),
    (["reenact", "{runs}/leftTurnKalman", "--range-scale", "nan", "--out", "{tmp}/o"], "range scale: must be in"),
    (["reenact", "{runs}/leftTurnKalman", "--pair-lag", "-0.05", "--out", "{tmp}/o"], "pair_lag_s: must be in"),
])
def test_bad_input_is_one_line(real_runs, tmp_path, capsys, argv, message):
    argv = [a.format(tmp=tmp_path, runs=real_runs) for a in argv]
    with pytest.raises(SystemExit) if "--seed" in argv else contextlib.nullcontext():
        assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and "Traceback" not in "\n".join(err)



def test_claims_count_found_again_among_the_runs_that_lost_the_truck():
    from calibration.runs.reenact import claims_text
    rows = [{"kalman": True, "lost_once": lost, "found_again": found, "rms_range_error_m": 0.2}
            for lost, found in ((True, True), (True, True), (True, False), (False, False))]
    rows += [{"kalman": False, "lost_once": True, "found_again": False, "rms_range_error_m": 0.5} for _ in range(4)]
    lines = claims_text(rows)
    assert lines[0].startswith("filter on : lost the truck in 3 of 4 runs, found it again in 0.67 [0.21, 0.94]")
    assert "rms range error against r_d 0.200 [0.200, 0.200] m" in lines[0]
    assert lines[1].startswith("filter off: lost the truck in 4 of 4 runs, found it again in 0.00 [0.00, 0.49]")


def test_claims_over_seeds_through_the_command(real_runs, tmp_path, capsys):
    out = tmp_path / "claims"
    assert main(["reenact", str(real_runs / "sporadicObscurationNoKalman"), "--seeds", "2", "--out", str(out),
                 "--quiet"]) == 0
    rows = (out / "claims.csv").read_text().splitlines()
    assert rows[0] == "kalman,seed,found_again,lost_once,lost_at_end,blind_s,rms_range_error_m,mean_range_m"
    assert len(rows) == 5 and [r.split(",")[:2] for r in rows[1:]] == [
        ["True", "0"], ["True", "1"], ["False", "0"], ["False", "1"]]
    assert "filter on minus off" in (out / "claims.md").read_text()


def test_a_run_without_frames_places_the_ball_at_the_logged_range(real_runs, tmp_path):
    import shutil

    from calibration.runs.reenact import prepare
    shutil.copy(real_runs / "sporadicObscurationNoKalman" / "telemetry.csv", tmp_path / "telemetry.csv")
    reenactment, _ = prepare(tmp_path)
    assert reenactment.range_scale == RangeScale(1.0, 0, "no frames")


@pytest.mark.slow
def test_the_re_enactments_page_video_and_figure(tmp_path):
    from tests.browser import page_problems
    from tests.videos import read_video
    from twin.viz.panels import TITLE_HEIGHT_PX
    from twin.viz.video import HALF_WIDTH_PX, OVERHEAD_SIZE_PX

    config = RunConfig(get_scenario("sporadic-obscuration"), seed=3, duration_s=4.0, preset_name="paper")
    run_and_write(config, tmp_path / "run", plot=False)
    reenact(tmp_path / "run", tmp_path / "re", video=True)
    problems = page_problems(tmp_path / "re" / "index.html")
    assert problems["title"] == "re-enactment of run"
    assert [src for src, _ in problems["images"]] == ["compare.png", "twin/range_angle.png"]
    assert [v[0] for v in problems["videos"]] == ["reenact.mp4"]
    assert not problems["broken_images"] and not problems["broken_videos"] and not problems["bad_links"]
    frames, _ = read_video(tmp_path / "re" / "reenact.mp4")
    # The recorded car's path (white) is drawn on the floor, and grows: below the legend, left half.
    overhead = [f[TITLE_HEIGHT_PX + 140:TITLE_HEIGHT_PX + OVERHEAD_SIZE_PX[0], :HALF_WIDTH_PX] for f in frames]
    at_start = np.all(overhead[0] > 235, axis=2)  # the scale bar's white, there from the start
    white = [int((np.all(o > 235, axis=2) & ~at_start).sum()) for o in overhead]
    assert 20 < white[len(white) // 2] < white[-1], white[::10]
