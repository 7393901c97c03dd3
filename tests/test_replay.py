"""controller/replay.py on the two runs recorded on the real 2019 car, with the flown2019 preset."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

from controller.params import preset
from controller.replay import compare, replay
from controller.runlog import load_run
from controller.telemetry import read_telemetry
from tests.conftest import REPO

FLOWN = preset("flown2019")
# Frames where the car's own mask had 4 px (below its 0.1 % minimum) and it logged no
# target; the reconstructed frames put 5-6 px there (shared/data/real_runs/README.md).
KNOWN_4PX_FRAMES = {58, 60, 61, 62, 63, 64, 65, 70, 73}
RUNS = [("leftTurnKalman", None), ("sporadicObscurationNoKalman", False)]


@pytest.fixture(scope="module", params=RUNS, ids=[r for r, _ in RUNS])
def detected(request, real_runs):
    name, kalman = request.param
    run = load_run(real_runs / name)
    return name, replay(run, FLOWN, kalman=kalman)


@pytest.fixture(scope="module", params=RUNS, ids=[r for r, _ in RUNS])
def from_log(request, real_runs):
    name, kalman = request.param
    return name, replay(load_run(real_runs / name), FLOWN, kalman=kalman, from_log=True)


def test_one_row_per_recorded_frame_in_order(detected):
    _, rp = detected
    assert np.array_equal(rp.replayed["t_s"], rp.run.log["t_s"])
    assert np.array_equal(rp.replayed["frame"], np.arange(rp.run.n_frames))


def test_visibility_agrees(detected):
    name, rp = detected
    c = compare(rp)
    disagree = set(np.flatnonzero(rp.run.log["visible"] != rp.replayed["visible"]).tolist())
    if name == "leftTurnKalman":
        assert c.visibility_agreement >= 0.98
    else:
        # The only disagreements are the README's 4-px frames; elsewhere the detector agrees everywhere.
        assert disagree <= KNOWN_4PX_FRAMES
        others = rp.run.n_frames - len(KNOWN_4PX_FRAMES)
        assert (others - len(disagree - KNOWN_4PX_FRAMES)) / others >= 0.98
        assert c.visibility_agreement >= 0.95


def test_masks_agree(detected):
    _, rp = detected
    c = compare(rp)
    assert c.iou_median_all >= 0.9
    assert c.iou_median_either >= 0.85   # the frames are a 4x4-block reconstruction of dithered video


def test_angle_within_half_a_degree(detected):
    _, rp = detected
    both = rp.run.log["visible"] & rp.replayed["visible"]
    err = np.abs(rp.run.log["angle_deg"][both] - rp.replayed["angle_deg"][both])
    assert np.mean(err <= 0.5) >= 0.9


def test_from_log_reproduces_the_filter_and_the_duties(from_log):
    name, rp = from_log
    log, ours = rp.run.log, rp.replayed
    rows = np.ones(rp.run.n_frames, bool) if rp.kalman_on else log["visible"]
    assert np.abs(log["kf_range_m"][rows] - ours["kf_range_m"][rows]).max() <= 0.005
    assert np.abs(log["kf_angle_deg"][rows] - ours["kf_angle_deg"][rows]).max() <= 0.2
    duty_err = np.maximum(np.abs(log["duty_left"] - ours["duty_left"]), np.abs(log["duty_right"] - ours["duty_right"]))
    # The log's times are rounded to 10 ms and its angles to 0.01 deg; where cos(phi) is
    # steep (7 sin(phi) per rad) that leaves one frame of leftTurnKalman at 0.008.
    assert np.mean(duty_err <= 0.005) >= 0.98
    assert duty_err.max() <= 0.01


def test_cli_writes_telemetry_and_prints_the_comparison(real_runs, tmp_path):
    out = tmp_path / "replay.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "cli.replay", str(real_runs / "leftTurnKalman"), "--preset", "flown2019",
         "--out", str(out)], cwd=REPO, capture_output=True, text=True, check=True)
    assert "visibility agreement: 100.0 %" in proc.stdout and "mask IoU median" in proc.stdout
    cols = read_telemetry(out)
    assert len(cols["t_s"]) == 91 and cols["kalman_on"].all()


def test_cli_refuses_a_folder_that_is_not_a_run(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "cli.replay", str(tmp_path)], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "no telemetry.csv" in proc.stderr and "Traceback" not in proc.stderr


# ---------------------------------------------------------------- memory: frames are streamed

LONG_RUN_FRAMES = 20_000
"""22 min at 15 Hz: 288 MB of 80x60 frames and 96 MB of masks if they were held in memory."""
PEAK_RSS_LIMIT_MB = 200
"""A Pi Zero has 512 MB; the interpreter with numpy and filterpy (which imports scipy) takes about 110 MB."""


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    """A twin-style run folder of 20,000 frames (deflate-compressed): the ball still, mid-image."""
    import dataclasses

    from controller.follower import Follower
    from controller.telemetry import TelemetryWriter

    out = tmp_path_factory.mktemp("long")
    frame = np.zeros((60, 80, 3), np.uint8)
    frame[25:32, 35:42] = (250, 240, 10)
    cmd = Follower(FLOWN, keep_mask=True).step(frame, 0.0)
    with TelemetryWriter(out / "telemetry.csv", flush_every_row=False) as w:
        for i in range(LONG_RUN_FRAMES):
            w.write(dataclasses.replace(cmd.record, t_s=i / 15, frame=i))
    n = LONG_RUN_FRAMES  # broadcast views: written in chunks, never 288 MB in this process
    np.savez_compressed(out / "frames.npz", camera=np.broadcast_to(frame, (n, 60, 80, 3)),
                        mask=np.broadcast_to(cmd.detection.mask, (n, 60, 80)), frame=np.arange(n))
    return out


MEASURE_PEAK_RSS = """
import resource, subprocess, sys
code = subprocess.run(sys.argv[1:]).returncode
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr)
sys.exit(code)
"""
"""Runs its arguments and prints their peak RSS (KiB). A small process of its own starts them: a
child's ru_maxrss counts the process it was forked from (here pytest, hundreds of MB with MuJoCo)."""


def _peak_rss_mb(argv):
    """Run ``argv``; its stdout and its own peak resident memory (MB)."""
    proc = subprocess.run([sys.executable, "-c", MEASURE_PEAK_RSS, *argv], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout, int(proc.stderr.splitlines()[-1]) / 1024


@pytest.mark.parametrize("from_log", [False, True], ids=["detect", "from-log"])
def test_20000_frames_replay_in_under_200_mb(long_run, from_log):
    out, peak_mb = _peak_rss_mb([sys.executable, "-m", "cli.replay", str(long_run)]
                                + (["--from-log"] if from_log else []))
    assert f"frames: {LONG_RUN_FRAMES}" in out and "visibility agreement: 100.0 %" in out
    if not from_log:  # every frame was detected and its mask compared with the recorded one
        assert "mask IoU median: 1.000" in out
    assert peak_mb < PEAK_RSS_LIMIT_MB, f"peak RSS {peak_mb:.0f} MB"


# ---------------------------------------------------------------- which params

def test_replay_uses_the_runs_own_params_and_says_so(real_runs, tmp_path, capsys):
    from cli.replay import main
    from controller.params import save_params

    run = tmp_path / "run"
    shutil.copytree(real_runs / "leftTurnKalman", run)
    assert main([str(run), "--from-log"]) == 0
    assumed = capsys.readouterr().out
    assert "params: preset flown2019 (assumed: the folder has no params.toml; give --preset or --params)" in assumed
    save_params(preset("paper"), run / "params.toml")   # the run says it flew with paper
    assert main([str(run), "--from-log"]) == 0
    recorded = capsys.readouterr().out
    assert f"params: {run / 'params.toml'} (recorded with the run)" in recorded
    assert main([str(run), "--from-log", "--preset", "paper"]) == 0
    explicit = capsys.readouterr().out
    assert "params: preset paper (--preset)" in explicit
    # paper's duties are far from the 2019 car's log, flown2019's are not: the file was used
    assert _max_duty_diff(recorded) == _max_duty_diff(explicit) > 0.1 > _max_duty_diff(assumed)
    assert main([str(run), "--from-log", "--preset", "flown2019"]) == 0
    assert _max_duty_diff(capsys.readouterr().out) == _max_duty_diff(assumed)


def test_params_file_layers_on_its_preset_line_else_on_preset(real_runs, tmp_path, capsys):
    """--params means what it means on every command: the file on top of its own preset line, else of --preset."""
    from cli.replay import main

    run = real_runs / "leftTurnKalman"
    plain, lined = tmp_path / "plain.toml", tmp_path / "lined.toml"
    plain.write_text("[tracker]\nenabled = true\n")
    lined.write_text('preset = "paper"\n[tracker]\nenabled = true\n')
    diffs, outs = {}, {}
    for name, options in (("flown", ["--preset", "flown2019"]), ("paper", ["--preset", "paper"]),
                          ("plain", ["--preset", "flown2019", "--params", str(plain)]),
                          ("plain_default", ["--params", str(plain)]),
                          ("lined", ["--preset", "flown2019", "--params", str(lined)])):
        assert main([str(run), "--from-log", *options]) == 0
        outs[name] = capsys.readouterr().out
        diffs[name] = _max_duty_diff(outs[name])
    assert f"params: {plain} (--params) on preset flown2019 (--preset)" in outs["plain"]
    assert f"params: {plain} (--params) on preset flown2019 (the default)" in outs["plain_default"]
    assert f"params: {lined} (--params) on preset paper (its preset line)" in outs["lined"]
    # a file without a preset line keeps --preset's values (the 2019 car's: its log's duties), or the
    # replay's default preset, flown2019; a file's own preset line wins over --preset
    assert diffs["plain"] == diffs["plain_default"] == diffs["flown"] < 0.1 < diffs["paper"] == diffs["lined"]


def _max_duty_diff(report: str) -> float:
    row = next(line for line in report.splitlines() if line.startswith("duty_left"))
    return float(row.split()[2])


def test_a_broken_recorded_params_file_is_named(real_runs, tmp_path, capsys):
    from cli.replay import main

    run = shutil.copytree(real_runs / "leftTurnKalman", tmp_path / "run")
    (run / "params.toml").write_text("[steering]\nsteer_gain = 'fast'\n")
    assert main([str(run), "--from-log"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"replay: {run / 'params.toml'}") and len(err.splitlines()) == 1
