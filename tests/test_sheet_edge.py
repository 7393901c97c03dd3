"""The sheet's edge: it slides across the line of sight (twin/sim/physics.py, Scenario.sheet_edge_m) at a speed
fitted to the frames next to a run's blind spans (calibration/runs/sheet_fit.py, `twin reenact --sheet-speed`)."""
import dataclasses
import json
import math

import numpy as np
import pytest

from calibration.runs.sheet_fit import SPEED_GRID_MPS, check_sheet_speed, edge_frames, fit_sheet_speed, seen_area_px
from cli import main
from controller.params import preset
from controller.perception import detect
from twin.run import RunConfig, run
from twin.scenario.catalog import SHEET_SPEED_2019_MPS, get_scenario
from twin.scenario.scenario_files import read_scenario, write_scenario
from twin.scenario.scenario_types import Scenario
from twin.sim.camera_config import CameraConfig
from twin.sim.onboard_camera import OnboardCamera
from twin.sim.physics import TwinPhysics
from twin.sim.pose import Pose2D

PAPER = preset("paper")


def _mask(physics: TwinPhysics, edge_m) -> np.ndarray:
    """The ball's mask (Eq. 11) on a frame with the sheet's leading edge at ``edge_m`` ("parked": no sheet)."""
    physics.hold_sheet(edge_m != "parked", None if edge_m == "parked" else edge_m)
    physics.sync_kinematics()
    camera = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    try:
        frame = camera.capture(physics.data.ptr, dt_s=0.1)
    finally:
        camera.close()
    return detect(frame, PAPER, with_mask=True).mask


def test_the_edge_on_the_line_of_sight_hides_the_balls_right_half():
    physics = TwinPhysics.from_world()
    physics.reset()
    physics.place_follower(Pose2D(-1.0, 0.0, 0.0))
    physics.place_ball(0.5, 0.0)  # on the camera's axis: its centre projects onto the principal point
    reach = physics.sheet_reach_m()
    # the silhouette's half-width in the sheet's plane: r / sqrt(d^2 - r^2) x the plane's distance
    assert reach == pytest.approx(0.035 / math.sqrt(0.5 ** 2 - 0.035 ** 2) * (0.5 - 0.12), rel=0.02)
    whole = _mask(physics, "parked")
    m = physics.model.ptr
    cut_px = m.cam_resolution[0, 0] / 2 - m.cam_intrinsic[0, 2] / m.cam_sensorsize[0, 0] * m.cam_resolution[0, 0]
    assert cut_px == pytest.approx(48.14, abs=0.01)  # follower.xml: principal point 8.14 px right of centre
    column = int(cut_px)  # the pixel column the line of sight falls in
    slack = int(whole.sum(axis=0).max())  # one column of pixels, partly hidden, or let in by the mask's threshold
    half = _mask(physics, 0.0)
    assert whole[:, :column].sum() - slack <= half.sum() <= whole[:, :column + 1].sum() + slack
    assert 0.3 <= half.sum() / whole.sum() <= 0.7
    assert np.flatnonzero(half.any(axis=0)).max() <= column  # what is left is the left part
    assert abs(int(_mask(physics, 1.05 * reach).sum()) - int(whole.sum())) <= slack  # beside the ball: all of it
    assert not _mask(physics, -1.05 * reach).any()  # over it: none


def test_the_edge_covers_at_each_spans_start_holds_and_clears_at_its_end():
    s = Scenario("t", "", 10.0, Pose2D(0, 0, 0), (), sheet_raised_s=((2.0, 4.0), (6.0, 6.05)), sheet_speed_mps=0.5)
    reach, half = 0.03, 0.105
    crossing = 2 * reach / 0.5
    assert s.sheet_edge_m(2.0, reach, half) == pytest.approx(-reach)               # all of the ball hidden
    assert s.sheet_edge_m(2.0 - crossing / 2, reach, half) == pytest.approx(0.0)   # half of it
    assert s.sheet_edge_m(2.0 - 1.01 * crossing, reach, half) is None              # none: parked
    assert s.sheet_edge_m(3.0, reach, half) == -half                               # held centred
    assert s.sheet_edge_m(4.0 - crossing / 2, reach, half) == pytest.approx(0.0)   # on its way out
    assert s.sheet_edge_m(4.0, reach, half) is None                                # clear at the span's end
    # a span shorter than a crossing: hidden at its start all the same, clear one crossing later
    assert s.sheet_edge_m(6.0, reach, half) == pytest.approx(-reach)
    assert s.sheet_edge_m(6.0 + crossing / 2, reach, half) == pytest.approx(0.0)
    assert s.sheet_edge_m(6.0 + crossing, reach, half) is None


def test_the_instant_sheet_is_the_limit_of_a_fast_one_and_the_default():
    instant = dataclasses.replace(get_scenario("sporadic-obscuration"), sheet_speed_mps=None)
    config = RunConfig(instant, PAPER, seed=3, duration_s=3.2)
    slow, fast, default = (run(dataclasses.replace(config, scenario=dataclasses.replace(instant, sheet_speed_mps=v)))
                           for v in (0.3, 20.0, None))
    t = default.columns["t_s"]
    raised = np.array([instant.sheet_raised(x) for x in t])
    assert np.array_equal(default.columns["sheet_raised"], raised) and raised.any()
    assert not default.columns["visible"][raised].any()  # hidden while up, in an instant
    # at 20 m/s an edge crosses the ball in about 3 ms: the frames see what the instant sheet's see
    assert np.array_equal(fast.columns["visible"], default.columns["visible"])
    # at 0.3 m/s the sheet is in front of part of the ball on frames before and after the span
    assert slow.columns["sheet_raised"].sum() > raised.sum()
    before = np.flatnonzero(slow.columns["sheet_raised"] & ~raised & (t < 2.0))
    assert len(before) and slow.columns["area_px"][before[-1]] < default.columns["area_px"][before[-1]] / 2


def test_the_sheet_speed_round_trips_through_a_scenario_file(tmp_path):
    moving = dataclasses.replace(get_scenario("sporadic-obscuration"), name="moving", sheet_speed_mps=0.123456789)
    path = write_scenario(moving, tmp_path, "a moving sheet")
    assert "sheet_speed_mps = 0.123456789" in path.read_text()
    assert read_scenario(path) == moving
    still = dataclasses.replace(moving, name="still", sheet_speed_mps=None)
    path = write_scenario(still, tmp_path, "an instant sheet")
    assert "sheet_speed_mps" not in path.read_text() and read_scenario(path).sheet_speed_mps is None


@pytest.mark.parametrize("value", [-0.5, 0.0, math.nan, math.inf, 21.0, "fast", True])
def test_a_bad_sheet_speed_is_one_line(tmp_path, value):
    with pytest.raises(ValueError, match=r"sheet_speed_mps: expected a speed in \(0, 20\] m/s") as err:
        Scenario("t", "", 1.0, Pose2D(0, 0, 0), (), sheet_speed_mps=value)
    assert "\n" not in str(err.value)
    text = "nan" if value != value else ("inf" if value == math.inf else json.dumps(value))
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "bad"\nduration_s = 5.0\nsheet_raised_s = [[1.0, 2.0]]\nsheet_speed_mps = {text}\n'
                    "[leader_start]\nx_m = 0.0\ny_m = 0.0\nyaw_deg = 0.0\n")
    with pytest.raises(ValueError, match="sheet_speed_mps: expected a speed") as err:
        read_scenario(path)
    assert "\n" not in str(err.value)
    if isinstance(value, str):
        with pytest.raises(ValueError, match=r"sheet speed \(auto, instant or m/s\): expected"):
            check_sheet_speed(value)


def test_a_bad_sheet_speed_option_is_one_line(real_runs, tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["reenact", str(real_runs / "leftTurnKalman"), "--sheet-speed", "-1", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert "sheet speed (auto, instant or m/s): expected a speed" in err[-1]
    assert check_sheet_speed("0.5") == 0.5 and check_sheet_speed("instant") == "instant"


def test_a_twin_run_from_a_scenario_file_is_re_enacted_with_its_own_sliding_sheet(tmp_path):
    from calibration.runs.reenact import prepare

    spans = ((0.8, 1.4), (2.0, 2.3))
    made = dataclasses.replace(get_scenario("sporadic-obscuration"), name="my-sheet", sheet_raised_s=spans,
                               sheet_speed_mps=0.5, duration_s=3.0)
    out = tmp_path / "made"
    run(RunConfig(read_scenario(write_scenario(made, tmp_path, "a file outside the catalog")), PAPER, seed=1), out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sheet_speed_mps"] == 0.5 and summary["sheet_raised_s"] == [list(span) for span in spans]
    again = prepare(out)[0].scenario
    assert again.sheet_speed_mps == 0.5 and again.sheet_raised_s == spans  # not the catalog's, not instant
    summary["sheet_raised_s"] = [[2.0, 1.0]]
    (out / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ValueError, match="summary.json: sheet_raised_s: expected 0 <= from < to"):
        prepare(out)


def test_the_fit_gets_back_the_speed_a_twin_run_was_made_with():
    made_mps = 0.45  # between the grid's 0.397 and 0.504
    truth = dataclasses.replace(get_scenario("sporadic-obscuration"), sheet_speed_mps=made_mps)
    config = RunConfig(truth, PAPER, seed=3, duration_s=5.0)
    made = run(config).columns
    recorded = seen_area_px(made["visible"], made["area_px"])

    def twin_area(speed):
        columns = run(dataclasses.replace(config, scenario=dataclasses.replace(truth, sheet_speed_mps=speed))).columns
        return seen_area_px(columns["visible"], columns["area_px"])

    frames = edge_frames(made["t_s"], truth.sheet_raised_s)
    assert len(frames) >= 8  # two spans' ends within the 5 s, 2 frames on each side of each
    fit = fit_sheet_speed(twin_area, recorded, frames)
    assert fit.score_px2 == 0.0 < fit.instant_score_px2
    assert fit.speed_mps == pytest.approx(made_mps, rel=0.05)
    assert fit.tied_mps[0] <= fit.speed_mps <= fit.tied_mps[1]
    assert SPEED_GRID_MPS[0] < fit.speed_mps < SPEED_GRID_MPS[-1]


def test_the_2019_obscuration_re_enacted_with_its_fitted_sheet(real_runs, tmp_path):
    from calibration.runs.reenact import reenact

    reenactment, compared = reenact(real_runs / "sporadicObscurationNoKalman", tmp_path / "sp")
    summary = json.loads((tmp_path / "sp" / "reenact.json").read_text())
    assert summary["sheet_speed_source"] == "fitted" and len(summary["sheet_raised_s"]) == 5
    assert len(summary["ball_too_small_s"]) == 3
    # fitted on spans 1-2 only (blind frames 16-24 and 42-58): 2 frames before, the first 2, the last 2, 2 after
    assert summary["sheet_fit_frames"] == [14, 15, 16, 17, 23, 24, 25, 26, 40, 41, 42, 43, 57, 58, 59, 60]
    # measured 2026-12-24: 0.378 m/s, mask-area RMS on the frames next to spans 1-2 (spans 3-5: the instant
    # stand-in); visibility 100 % (96.3 % with the sheet sliding over spans 3-5 too), range RMS 0.201 m
    assert summary["sheet_speed_mps"] == pytest.approx(SHEET_SPEED_2019_MPS, rel=0.1)
    assert summary["sheet_fit_score_px2"] < summary["sheet_fit_instant_score_px2"]
    frame15 = compared.table["twin_range_m"][15]  # the last frame before the first span: real 1.452 m (8 px)
    assert frame15 > 0.8  # a spike a robust filter has to reject (0.599 m with the instant sheet)
    assert summary["rms_range_m"] < 0.223  # 0.223 m with the instant sheet
    assert summary["visibility_agreement"] == 1.0  # 96.3 % with the sheet sliding over spans 3-5 too
    assert np.allclose(summary["twin_blind_spans"], summary["real_blind_spans"], atol=1e-6)


def test_a_span_whose_frames_kept_a_sub_threshold_mask_is_not_the_sheet():
    from calibration.runs.sheet_fit import too_small_spans

    t = np.arange(10) * 0.1
    mask = np.array([30, 30, 0, 0, 30, 4, 4, 30, 4, 0])  # the 2019 car's masks: 0 under the sheet, 4 px far off
    spans = ((0.2, 0.4), (0.5, 0.7), (0.8, 0.95))
    # the first is empty (the sheet); the second keeps 4 px on each frame (too small); the third has an empty frame
    assert too_small_spans(t, spans, mask) == ((0.5, 0.7),)
    assert too_small_spans(t, (), mask) == () and too_small_spans(t, ((0.95, 0.99),), mask) == ()  # no frame in it


def test_a_too_small_span_keeps_the_instant_stand_in_under_a_moving_sheet():
    from calibration.runs.reenact import ReenactedScenario

    spans = ((2.0, 4.0), (6.0, 6.05))
    s = ReenactedScenario("t", "", 10.0, Pose2D(0, 0, 0), (), sheet_raised_s=spans, sheet_speed_mps=0.5,
                          ball_too_small_s=spans[1:])
    sheet_only = Scenario("t", "", 10.0, Pose2D(0, 0, 0), (), sheet_raised_s=spans[:1], sheet_speed_mps=0.5)
    reach, half = 0.03, 0.105
    crossing = 2 * reach / 0.5
    for t_s in (2.0 - crossing / 2, 2.0, 3.0, 4.0 - crossing / 2, 4.0, 7.0):  # the sheet's span: it slides
        assert s.sheet_edge_m(t_s, reach, half) == sheet_only.sheet_edge_m(t_s, reach, half)
    # the too-small span: centred for the whole of it, clear just before and at its end (no partial cover)
    assert s.sheet_edge_m(6.0, reach, half) == s.sheet_edge_m(6.049, reach, half) == -half
    assert s.sheet_edge_m(6.0 - crossing / 4, reach, half) is None and s.sheet_edge_m(6.05, reach, half) is None
    assert s.sheet_spans_s == spans[:1] and s.sheet_raised(6.01)


def test_the_2019_obscurations_last_three_spans_are_a_far_ball_not_the_sheet(real_runs):
    from calibration.runs.reenact import prepare

    sporadic, _ = prepare(real_runs / "sporadicObscurationNoKalman")
    spans = sporadic.scenario.sheet_raised_s
    # frames.npz: 0 px on every blind frame of spans 1-2 but frame 58 (4 px, the sheet's exit); 4 px on every
    # blind frame of spans 3-5, after the sheet had left the image at frame 61
    assert len(spans) == 5 and sporadic.scenario.ball_too_small_s == spans[2:] and sporadic.sheet_spans_s == spans[:2]
    left_turn, _ = prepare(real_runs / "leftTurnKalman")
    assert left_turn.scenario.sheet_raised_s == () and left_turn.scenario.ball_too_small_s == ()
