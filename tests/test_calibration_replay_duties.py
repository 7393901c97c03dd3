"""calibration/runs/replay_duties.py and `twin replay-duties`: logged duties on the twin, both cameras' yaw rates."""
import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

import calibration
from calibration.runs.replay_duties import BIN_COLUMNS, FRAME_COLUMNS, START, drive_logged_duties, replay_run
from cli import main
from controller.telemetry import read_telemetry
from tests.cli_support import write_duty_run
from twin.sim.camera_config import CameraConfig
from twin.sim.chassis_params import load_chassis

SECTION3 = Path(calibration.__file__).parent / "fit" / "twin_section3.toml"


def _cut_2019_run(real_runs, tmp_path, first: int, last: int):
    """Rows ``first``..``last`` of leftTurnKalman as their own run folder (times from 0 again)."""
    source = real_runs / "leftTurnKalman"
    out = tmp_path / "cut"
    out.mkdir()
    with open(source / "telemetry.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1 + first:2 + last]
    t0 = float(body[0][header.index("time_s")]) - 0.1
    for row in body:
        row[header.index("time_s")] = f"{float(row[header.index('time_s')]) - t0:.2f}"
    with open(out / "telemetry.csv", "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([header] + body)
    with np.load(source / "frames.npz") as npz:
        np.savez(out / "frames.npz", camera=npz["camera"][first:last + 1], mask=npz["mask"][first:last + 1],
                 frame=npz["frame"][first:last + 1])
    return out


def test_replay_of_the_2019_pivot(real_runs, tmp_path, capsys):
    """Frames 40-60 of leftTurnKalman (duties 0.26 / 1.0 held): the real frames read a pivot of 40-70 deg/s
    (the shared README's phaseCorrelate: 44-53), the twin's true rate over the same windows its gyro's."""
    run = _cut_2019_run(real_runs, tmp_path, 40, 60)
    out = tmp_path / "out"
    assert main(["replay-duties", str(run), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "21 frames replayed" in printed and "0.26    1.00" in printed
    assert "per frame, twin minus real over the run's" in printed and "yaw over the run: twin +" in printed
    frames = read_telemetry(out / "replay.csv")
    assert tuple(frames) == FRAME_COLUMNS and len(frames["t_s"]) == 21
    assert np.array_equal(frames["frame"], np.arange(40, 61))
    real = frames["real_yaw_rate_dps"]
    assert np.isfinite(real).sum() >= 15 and 40.0 < np.nanmedian(real) < 70.0
    steady = frames["t_s"] > 1.0  # the twin spun up from rest at the cut's start
    assert np.nanmedian(frames["twin_true_yaw_rate_dps"][steady]) == pytest.approx(
        np.median(frames["twin_gyro_dps"][steady]), rel=0.03)
    table = read_telemetry(out / "by_duty.csv")
    assert tuple(table) == BIN_COLUMNS
    pivot = list(table["duty_left"]).index(0.3)
    assert table["duty_right"][pivot] == 1.0 and table["duty_left_median"][pivot] == pytest.approx(0.2588, abs=1e-3)
    assert table["real_frames"][pivot] <= 21 and table["judged"][pivot]
    assert (out / "replay.png").stat().st_size > 10_000


def test_replaying_a_twin_run_reproduces_its_frames(tmp_path):
    """A run folder in this project's columns, made by the twin itself at the replay's start and seed:
    the replay renders the same frames, so both odometries agree exactly and the RMS difference is 0."""
    t_s = np.r_[0.1 * np.arange(1, 9), 0.8 + 0.12 * np.arange(1, 7)]
    duty_left = np.where(t_s < 0.5, 1.0, 0.0)
    duty_right = np.ones_like(t_s)
    made = drive_logged_duties(t_s, duty_left, duty_right, camera=CameraConfig(), start=START, seed=3)
    run = write_duty_run(tmp_path / "twin_run", t_s, duty_left, duty_right, made.frames)
    replay = replay_run(run, seed=3)
    cols = replay.columns
    assert np.array_equal(cols["real_yaw_rate_dps"], cols["twin_yaw_rate_dps"], equal_nan=True)
    assert np.array_equal(cols["twin_yaw_deg"], made.yaw_deg)
    for row in replay.bins:
        assert row["rms_twin_minus_real_dps"] == 0.0 or np.isnan(row["rms_twin_minus_real_dps"])
    assert cols["twin_gyro_dps"][-1] > 100.0  # the spin the duties asked for


def test_bad_run_folders_get_one_line(real_runs, tmp_path, capsys):
    no_frames = tmp_path / "no_frames"
    no_frames.mkdir()
    shutil.copy(real_runs / "leftTurnKalman" / "telemetry.csv", no_frames)
    assert main(["replay-duties", str(no_frames)]) == 2
    err = capsys.readouterr().err
    assert "no frames.npz" in err and len(err.strip().splitlines()) == 1
    bad_duty = _cut_2019_run(real_runs, tmp_path, 0, 5)
    text = (bad_duty / "telemetry.csv").read_text().replace(",1.0,0.94534051828,", ",1.5,0.94534051828,")
    (bad_duty / "telemetry.csv").write_text(text)
    assert main(["replay-duties", str(bad_duty)]) == 2
    assert "in [0, 1]" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["replay-duties", str(bad_duty), "--start", "1,2"])
    assert main(["replay-duties", str(bad_duty), "--overhead", str(bad_duty / "telemetry.csv")]) == 2
    assert "--video-offset" in capsys.readouterr().err


def test_the_model_meets_the_pivot_the_section3_fit_misses(real_runs, tmp_path):
    """Frames 30-60 of leftTurnKalman (the approach, then the pivot at 0.26 / 1.0): the Section-III-only fit
    (calibration/fit/twin_section3.toml, grip 0.34) pivots at more than twice the real rate; the model (fitted
    to the runs too, grip 0.84) keeps the rolling inner side rolling and meets the run within 15 %."""
    run = _cut_2019_run(real_runs, tmp_path, 30, 60)
    section3 = replay_run(run, physics=load_chassis(SECTION3)).bins
    model = replay_run(run).bins
    for bins in (model, section3):
        assert [round(b["duty_left_median"], 2) for b in bins] == [0.26] and bins[0]["judged"]
    assert section3[0]["true_over_real"] > 2.0 and not section3[0]["within_true"]
    assert model[0]["true_over_real"] == pytest.approx(1.0, abs=0.15) and model[0]["within_true"]


def test_the_verdict_judges_nothing_without_a_bin_of_enough_frames():
    from calibration.runs.replay_duties import MIN_BIN_FRAMES, bins_verdict

    few = [{"judged": False, "within_true": False}]
    assert bins_verdict(few) == f"target: no duty bin with >= {MIN_BIN_FRAMES} real frames: not judged"
    assert bins_verdict([{"judged": True, "within_true": True}, *few]).startswith("target: 1 of 1 duty bins")
    assert bins_verdict([{"judged": True, "within_true": False}]).endswith(": NOT met")


def test_frames_delivered_in_pairs_give_the_twin_the_runs_small_and_large_shifts(real_runs, tmp_path):
    """leftTurnKalman frames 30-71 (the approach, then the pivot at 0.26 / 1.0): the real frames' single-frame
    yaws alternate small / large (std 3.9 deg in the steady pivot). Rendered at the logged times, the twin's do
    not (std 1.6); rendered at the paired capture times (pair lag 0.05 s) they do, and the frame-by-frame
    difference falls by more than a third."""
    run = _cut_2019_run(real_runs, tmp_path, 30, 71)
    spread, error = {}, {}
    for lag in (0.0, 0.05):
        replay = replay_run(run, camera=CameraConfig(pair_lag_s=lag))
        steady = np.arange(len(replay.columns["t_s"])) >= 44 - 30
        real, twin = replay.real.pair_yaw_deg, replay.twin.pair_yaw_deg
        both = steady & replay.real.pair_consistent & replay.twin.pair_consistent
        spread[lag], error[lag] = np.nanstd(twin[steady]), np.sqrt(np.mean((twin - real)[both] ** 2))
        real_spread = np.nanstd(real[steady])
    assert spread[0.0] < 0.5 * real_spread and spread[0.05] == pytest.approx(real_spread, rel=0.2)
    assert error[0.05] < 0.7 * error[0.0]


def test_frame_fit_is_the_rms_over_consistent_frames_and_their_pivot_part():
    from calibration.runs.replay_duties import frame_fit
    columns = {"real_yaw_rate_dps": np.array([50.0, 50.0, np.nan, 0.0, 10.0]),
               "real_pair_consistent": np.array([True, True, True, True, False]),
               "duty_left": np.array([0.26, 0.26, 0.26, 1.0, 0.26]), "duty_right": np.array([1.0, 1.0, 1.0, 1.0, 1.0]),
               "twin_true_yaw_rate_dps": np.array([53.0, 46.0, 40.0, 2.0, 99.0]),
               "twin_yaw_rate_dps": np.array([50.0, np.nan, 40.0, 1.0, 99.0])}
    fit = frame_fit(columns)
    assert fit.frames == 3 and fit.pivot_frames == 2
    assert fit.true_rms_dps == pytest.approx(np.sqrt((9 + 16 + 4) / 3))
    assert fit.true_pivot_rms_dps == pytest.approx(np.sqrt((9 + 16) / 2))
    assert fit.frames_rms_dps == pytest.approx(np.sqrt(1 / 2)) and fit.frames_pivot_rms_dps == 0.0


def test_the_replay_against_a_video_of_itself_is_0_cm_off_and_turns_alike(real_runs, tmp_path, capsys):
    """The replayed follower's own path, moved rigidly and 2 s later, as the overhead video's track: 0 cm after the
    best rigid move, and the video's turn over the run is the twin's."""
    from calibration.overhead import tracks as overhead

    run = _cut_2019_run(real_runs, tmp_path, 30, 60)
    assert main(["replay-duties", str(run), "--out", str(tmp_path / "first")]) == 0
    frames = read_telemetry(tmp_path / "first" / "replay.csv")
    angle = np.radians(30.0)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    xy = np.column_stack([frames["twin_x_m"], frames["twin_y_m"]]) @ rot.T + [0.5, 1.0]
    ones = np.ones(len(xy))
    track = overhead.write_table(tmp_path / "overhead_track.csv", overhead.TRACK_COLUMNS,
                                 np.column_stack([frames["t_s"] + 2.0, 0 * xy, ones, xy, ones]))
    capsys.readouterr()
    assert main(["replay-duties", str(run), "--out", str(tmp_path / "second"), "--overhead", str(track),
                 "--video-offset", "2"]) == 0
    line = [text for text in capsys.readouterr().out.splitlines() if text.startswith("overhead video")][0]
    twin, video = (float(v) for v in line.split("twin ")[-1].split(" deg, video "))
    assert "follower 0.0 cm RMS" in line and twin == pytest.approx(video, abs=0.1) and twin > 45.0
