"""The joint fit (calibration/fit): a run's overhead-video track and the camera's pair timing as measurements, and
the residual of each part (Section III, each run's per-frame yaw rate, each video track) against its target."""
import dataclasses
import tomllib

import numpy as np
import pytest

from calibration.fit.joint_parts import joint_parts
from calibration.fit.measurements import DEFAULT_MEASUREMENTS, Run, load_measurements, measurements_from_dict
from calibration.fit.physics_fit import PAIR_LAG, fit_physics, observe
from calibration.fit.run_fit import load_series, track_fit, track_residuals, twin_run
from calibration.overhead import tracks as overhead
from calibration.runs.odometry import window_rates
from calibration.runs.replay_duties import START, drive_logged_duties, frame_fit, replay_run
from cli import main
from controller.params import preset
from tests.cli_support import write_duty_run
from twin.sim.camera_config import CameraConfig
from twin.sim.chassis_params import model_chassis

STEERING = preset("paper").steering
SECTION3 = dataclasses.replace(load_measurements(), run=())
SEED = 3
VIDEO_OFFSET_S = 2.0


def _twin_made_run(folder, pair_lag_s: float = 0.0):
    """A run folder made by the twin at the replay's start and seed (a pivot, then a spin): its telemetry, its
    frames and, beside it, its follower's true track moved rigidly (30 deg, 0.5 m, 1 m) as an overhead video's,
    ``VIDEO_OFFSET_S`` later."""
    t_s = np.r_[0.1 * np.arange(1, 9), 0.8 + 0.12 * np.arange(1, 8)]
    duty_left = np.where(t_s < 0.5, 1.0, 0.26)
    duty_right = np.ones_like(t_s)
    made = drive_logged_duties(t_s, duty_left, duty_right, camera=CameraConfig(pair_lag_s=pair_lag_s), start=START,
                               seed=SEED)
    write_duty_run(folder, t_s, duty_left, duty_right, made.frames)
    angle = np.radians(30.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    xy = np.column_stack([made.x_m, made.y_m]) @ rotation.T + [0.5, 1.0]
    ones = np.ones(len(xy))
    video_t = made.capture_s + VIDEO_OFFSET_S
    overhead.write_table(folder / "overhead_track.csv", overhead.TRACK_COLUMNS,
                         np.column_stack([video_t, 0 * xy, ones, xy, ones]))
    return folder


@pytest.fixture(scope="module")
def twin_made(tmp_path_factory):
    folder = _twin_made_run(tmp_path_factory.mktemp("joint") / "twin_run")
    run = Run(folder, 20.0, folder / "overhead_track.csv", VIDEO_OFFSET_S, 0.01)
    return folder, load_series(run)


def test_the_video_residual_of_a_twin_made_run_against_its_own_track_is_zero(twin_made):
    _, series = twin_made
    truth = twin_run(series, model_chassis())
    fit = track_fit(series, truth)
    assert fit.frames == len(series.t_s) and fit.rms_m < 1e-3  # the track's 4 decimals: 0.1 mm
    assert np.max(np.abs(track_residuals(series, truth))) < 0.05  # in sigmas of 1 cm
    grippier = twin_run(series, dataclasses.replace(model_chassis(), tyre_friction=0.4))
    assert track_fit(series, grippier).rms_m > max(0.005, 20 * fit.rms_m)  # another car is seen
    assert len(track_residuals(series, grippier)) == 2 * fit.frames


def test_the_parts_of_a_twin_made_run_match_replay_duties_frame_fit(twin_made):
    """Another car (grip 0.5) against the run: the part's per-frame RMS is ``frame_fit`` of ``twin replay-duties``'s
    columns (its true heading taken over the run's own windows); the car that made the run meets every run target."""
    folder, series = twin_made
    measurements = dataclasses.replace(SECTION3, run=(Run(folder, 20.0),))
    other = dataclasses.replace(model_chassis(), tyre_friction=0.5)
    parts = joint_parts(measurements, observe(other, measurements, STEERING, [series]), [series])
    replay = replay_run(folder, physics=other, seed=SEED)
    columns = {**replay.columns, "twin_true_yaw_rate_dps": window_rates(
        replay.columns["t_s"], replay.columns["twin_yaw_deg"], replay.real.rate_from, replay.real.rate_to)}
    reference = frame_fit(columns)
    (run,) = parts.runs
    assert (run.frames, run.pivot_frames) == (reference.frames, reference.pivot_frames) and run.pivot_frames > 3
    assert run.yaw_rms_dps == pytest.approx(reference.true_rms_dps, rel=1e-9) and run.yaw_rms_dps > 3.0
    assert run.pivot_yaw_rms_dps == pytest.approx(reference.true_pivot_rms_dps, rel=1e-9)
    report = parts.to_dict()
    assert set(report) == {"pair_lag_s", "met", "targets", "section3", "runs"}
    assert [row["measurement"] for row in report["section3"]][:2] == ["speed at duty 1", "speed at duty 0.6"]
    assert len(report["section3"]) == len(SECTION3.straight) + len(SECTION3.spin)
    assert {"yaw_rms_dps", "pivot_yaw_rms_dps", "track_rms_cm", "track_frames", "yaw_within",
            "pivot_within", "track_within"} <= set(report["runs"][0])
    assert report["runs"][0]["track_rms_cm"] == pytest.approx(100 * run.track_rms_m) and run.track_rms_m > 0.005
    assert report["targets"] == 5 + 3 and report["met"] == sum(r.within for r in parts.section3) + sum(
        (run.yaw_within, run.pivot_within, run.track_within))
    (own,) = joint_parts(measurements, observe(model_chassis(), measurements, STEERING, [series]), [series]).runs
    # the run's rates are its odometry's, not the truth: the car that made it is off by the odometry's own error
    assert own.yaw_rms_dps < min(2.0, run.yaw_rms_dps / 2) and own.track_rms_m < 1e-3
    assert own.yaw_within and own.pivot_within and own.track_within


def test_the_pair_lag_is_fitted_from_a_run_captured_in_pairs(tmp_path):
    """A twin-made run whose frames came in pairs 0.04 s apart: its rates' windows are fitted best at 0.04 s."""
    folder = _twin_made_run(tmp_path / "paired", pair_lag_s=0.04)
    series = load_series(Run(folder, 2.0))
    at = {lag: twin_run(series, model_chassis(), pair_lag_s=lag).rate_dps for lag in (0.0, 0.04)}
    used = series.used
    assert np.max(np.abs(at[0.04][used] - at[0.0][used])) > 1.0  # the lag moves the sampled headings
    fit = fit_physics(SECTION3, model_chassis(), STEERING, fitted=(PAIR_LAG,), series=[
        dataclasses.replace(series, real_rate_dps=np.where(used, at[0.04], np.nan))], pair_lag_s=0.0,
        max_evaluations=12)
    assert fit.pair_lag_s == pytest.approx(0.04, abs=0.004) and PAIR_LAG in fit.sigma
    with pytest.raises(ValueError, match="pair_lag_s: fitted only with recorded runs"):
        fit_physics(SECTION3, model_chassis(), STEERING, fitted=(PAIR_LAG,))


def _with_run(**entry):
    data = tomllib.loads(DEFAULT_MEASUREMENTS.read_text())
    data["run"] = [{"path": "runs/a", "sigma_dps": 20.0, **entry}]
    return data


def test_the_video_fields_are_optional_and_the_track_is_relative_to_the_file(tmp_path):
    (plain,) = measurements_from_dict(_with_run(), tmp_path).run
    assert (plain.overhead_track, plain.video_offset_s, plain.sigma_track_m) == (None, None, None)
    (video,) = measurements_from_dict(_with_run(overhead_track="a/track.csv", video_offset_s=7,
                                                sigma_track_m=0.05), tmp_path).run
    assert video.overhead_track == tmp_path / "a" / "track.csv" and video.path == tmp_path / "runs" / "a"
    assert (video.video_offset_s, video.sigma_track_m) == (7.0, 0.05) and isinstance(video.video_offset_s, float)


@pytest.mark.parametrize("entry,message", [
    ({"overhead_track": "t.csv", "sigma_track_m": 0.05}, r"^run\[0\]\.video_offset_s: missing \(an overhead_track"),
    ({"overhead_track": "t.csv", "video_offset_s": 7.0}, r"^run\[0\]\.sigma_track_m: missing"),
    ({"video_offset_s": 7.0}, r"^run\[0\]\.video_offset_s: only with an overhead_track$"),
    ({"sigma_track_m": 0.05}, r"^run\[0\]\.sigma_track_m: only with an overhead_track$"),
    ({"overhead_track": "t.csv", "video_offset_s": 7.0, "sigma_track_m": 0.0},
     r"^run\[0\]\.sigma_track_m: must be in \(0, 10\], got 0\.0$"),
    ({"overhead_track": "t.csv", "video_offset_s": "late", "sigma_track_m": 0.05},
     r"^run\[0\]\.video_offset_s: expected a number, got 'late'$"),
    ({"overhead_track": "t.csv", "video_offset_s": float("inf"), "sigma_track_m": 0.05},
     r"^run\[0\]\.video_offset_s: must be finite"),
    ({"overhead_track": "", "video_offset_s": 7.0, "sigma_track_m": 0.05},
     r"^run\[0\]\.overhead_track: expected a non-empty string, got ''$"),
    ({"overhead_track": 3, "video_offset_s": 7.0, "sigma_track_m": 0.05},
     r"^run\[0\]\.overhead_track: expected a non-empty string, got 3$"),
])
def test_bad_video_fields_are_one_line(entry, message):
    with pytest.raises(ValueError, match=message) as err:
        measurements_from_dict(_with_run(**entry))
    assert "\n" not in str(err.value)


def test_a_track_that_cannot_be_used_is_one_line(twin_made, tmp_path):
    folder, _ = twin_made
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,x\n1,2\n")
    with pytest.raises(ValueError, match=r"bad\.csv: expected the columns t_s, truck_x_m"):
        load_series(Run(folder, 20.0, bad, VIDEO_OFFSET_S, 0.05))
    with pytest.raises(ValueError, match=r"overhead_track\.csv: the follower is placed in 0 video frames within the "
                                         r"log at video_offset_s = 100 s"):
        load_series(Run(folder, 20.0, folder / "overhead_track.csv", 100.0, 0.05))


def test_calibrate_refuses_a_bad_pair_lag_in_one_line(capsys):
    assert main(["calibrate", "--pair-lag", "0.5", "--quiet"]) == 2
    assert "--pair-lag 0.5: expected seconds in [0, 0.09]" in capsys.readouterr().err
    assert main(["calibrate", "--fit-pair-lag", "--no-runs", "--quiet"]) == 2
    assert "--fit-pair-lag: needs the file's [[run]] entries" in capsys.readouterr().err
