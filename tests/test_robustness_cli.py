"""Bad input to the commands, driven through their command lines as a user types them: each ends in one
line and exit code 2 (a safe stop of the car: one line and exit code 1), within a bounded time and
memory, before any work is done; and what a user sees of a good run (bars, help, videos, files).

Every count a command takes has a bound stated in its ``--help``: seeds 0-4294967295 (a 32-bit seed,
what numpy, the tables and Parquet's int64 hold), a sweep's cells at most 100000, ``twin reenact
--seeds`` at most 1000, a run's duration at most an hour.
"""
from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import os
import re
import resource
import shutil
import struct
import subprocess
import sys
import termios
import time
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.cli_support import address_space_capped
from tests.conftest import REPO

BIN = Path(sys.executable).parent
CIRCLE_TOML = str(REPO / "data" / "overhead" / "30sCircle.toml")
LEFT_TURN = str(REPO / "data" / "real_runs" / "leftTurnKalman")
MAX_SEED = 2 ** 32 - 1
FAST_S = 90
"""Time allowed to a command that must refuse its input before any work (MuJoCo's import included, 2 busy cores)."""


def _twin(*argv: str, env: dict | None = None, timeout: float = FAST_S, limit_bytes: int | None = None,
          own_process: bool = False) -> subprocess.CompletedProcess:
    """``twin ARGV``: in this process (``cli.main``, MuJoCo loaded once), or in a new one with ``env``, with
    its address space capped at ``limit_bytes``, or ``own_process``."""
    if env is None and limit_bytes is None and not own_process:
        return _in_this_process(argv)

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    return subprocess.run([str(BIN / "twin"), *argv], capture_output=True, text=True, timeout=timeout, cwd=REPO,
                          env=env or dict(os.environ), preexec_fn=cap if limit_bytes else None)


def _in_this_process(argv: tuple[str, ...]) -> subprocess.CompletedProcess:
    """``cli.main(argv)`` with what it prints caught, as a finished process (argparse's exit caught too)."""
    from cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as stop:
            code = stop.code
    return subprocess.CompletedProcess(["twin", *argv], code, out.getvalue(), err.getvalue())


def _refused(done: subprocess.CompletedProcess, *phrases: str) -> str:
    """The one error line of a command that refused its input (exit code 2), checked for ``phrases``."""
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and len(lines) == 1, done.stderr[-3000:]
    for phrase in phrases:
        assert phrase in lines[0], lines[0]
    return lines[0]


def _help(*command: str) -> str:
    done = _twin(*command, "--help")
    assert done.returncode == 0, done.stderr
    return " ".join(done.stdout.split())


@pytest.fixture(scope="module")
def twin_run(tmp_path_factory) -> Path:
    """The folder of `twin run circle --duration 2 --save-frames`."""
    out = tmp_path_factory.mktemp("circle") / "run"
    done = _twin("run", "circle", "--duration", "2", "--save-frames", "--out", str(out), "--quiet", timeout=300)
    assert done.returncode == 0, done.stderr
    return out


# ---------------------------------------------------------------- make-scenario and scenario files

def test_make_scenario_takes_a_twin_run_folder_and_twin_run_runs_the_file(twin_run, tmp_path):
    done = _twin("make-scenario", str(twin_run), "--name", "from-twin", "--out", str(tmp_path), timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    made = tomllib.loads((tmp_path / "from-twin.toml").read_text(encoding="utf-8"))
    assert made["duration_s"] == pytest.approx(2.0, abs=0.2) and "twin" in made["source"]
    run = _twin("run", str(tmp_path / "from-twin.toml"), "--duration", "0.5", "--out", str(tmp_path / "r"), "--quiet",
                timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.startswith("from-twin (filter on)")


DESCRIPTION = 'two\nlines, a \x01 control, a tab\t, "quotes" and a \\ backslash'


def _user_env(tmp_path: Path) -> dict:
    return dict(os.environ, XDG_DATA_HOME=str(tmp_path / "xdg"))


def _package_scenario_files() -> set[Path]:
    return {p for p in (REPO / "twin").rglob("*.toml")}


def test_make_scenario_escapes_its_text_and_writes_to_the_users_folder_not_the_package(tmp_path, monkeypatch):
    before = _package_scenario_files()
    env = _user_env(tmp_path)
    monkeypatch.setenv("XDG_DATA_HOME", env["XDG_DATA_HOME"])
    done = _twin("make-scenario", CIRCLE_TOML, "--name", "mine", "--description", DESCRIPTION)
    assert done.returncode == 0, done.stderr
    path = tmp_path / "xdg" / "follower-twin" / "scenarios" / "mine.toml"
    assert str(path) in done.stdout
    assert tomllib.loads(path.read_text(encoding="utf-8"))["description"] == DESCRIPTION
    assert _package_scenario_files() == before
    listed = _twin("list", env=env)  # a new process: the catalog is read once, at import
    assert listed.returncode == 0 and listed.stderr == "", listed.stderr
    assert re.search(r"^mine\s", listed.stdout, re.M) and re.search(r"^circle-2019\s", listed.stdout, re.M)


def test_one_bad_scenario_file_warns_once_naming_it_and_the_others_load(tmp_path):
    folder = tmp_path / "xdg" / "follower-twin" / "scenarios"
    folder.mkdir(parents=True)
    assert _twin("make-scenario", CIRCLE_TOML, "--name", "good", "--out", str(folder)).returncode == 0
    bad = folder / "bad.toml"
    bad.write_text('name = "bad\ndescription = 3\n', encoding="utf-8")
    listed = _twin("list", env=_user_env(tmp_path))
    assert listed.returncode == 0, listed.stderr
    lines = listed.stderr.splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "Traceback" not in listed.stderr, listed.stderr
    for name in ("good", "circle", "left-turn-2019"):
        assert re.search(rf"^{name}\s", listed.stdout, re.M), listed.stdout
    assert not re.search(r"^bad\s", listed.stdout, re.M)


# ---------------------------------------------------------------- overhead calibrations

LABELS = """name = "synthetic"
[camera]
focal_px = 1030.0
height_m = 0.65
pitch_deg = 20.0
[labels]
floor_polygon_px = {polygon}
ball_start_px = [640.0, 300.0]
ball_start_diameter_px = {diameter}
follower_start_px = [700.0, 600.0]
"""
POLYGON = "[[0, 0], [1280, 0], [1280, 720], [0, 720]]"


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> Path:
    """Six frames of a brown floor with a yellow ball, 1280 x 720 (what `twin overhead-track` reads)."""
    path = tmp_path_factory.mktemp("clip") / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 20.0, (1280, 720))
    for k in range(6):
        frame = np.full((720, 1280, 3), (40, 60, 90), np.uint8)
        cv2.circle(frame, (640 + 4 * k, 300), 15, (120, 250, 230), -1)
        writer.write(frame)
    writer.release()
    return path


@pytest.mark.parametrize("polygon,diameter,phrases", [
    (POLYGON, "0", ("labels.ball_start_diameter_px", "0")),
    (POLYGON, "-36", ("labels.ball_start_diameter_px", "-36")),
    ("[[100, 100]]", "30", ("labels.floor_polygon_px", "3")),
])
def test_an_overhead_calibration_out_of_bounds_is_one_line(clip, tmp_path, polygon, diameter, phrases):
    calib = tmp_path / "run.toml"
    calib.write_text(LABELS.format(polygon=polygon, diameter=diameter), encoding="utf-8")
    done = _twin("overhead-track", str(clip), "--calib", str(calib), "--out", str(tmp_path / "out"))
    _refused(done, str(calib), *phrases)


def test_an_overhead_calibration_with_an_unknown_key_is_one_line(clip, tmp_path):
    calib = tmp_path / "run.toml"
    calib.write_text(LABELS.format(polygon=POLYGON, diameter="30").replace("pitch_deg", "focal_mm = 3.0\npitch_deg"),
                     encoding="utf-8")
    done = _twin("overhead-track", str(clip), "--calib", str(calib), "--out", str(tmp_path / "out"))
    _refused(done, str(calib), "camera.focal_mm")


# ---------------------------------------------------------------- sweep specs

def _spec(tmp_path: Path, seeds: str, extra: str = "") -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(f'name = "tiny"\nduration_s = 0.3\n{seeds}\n[[test]]\nname = "c"\nscenario = "straight"\n{extra}',
                    encoding="utf-8")
    return path


def _sweep(spec: Path, out: Path, *options: str, **kwargs) -> subprocess.CompletedProcess:
    return _twin("sweep", str(spec), "--out", str(out), "--quiet", *options, **kwargs)


@pytest.mark.parametrize("seeds", ["seeds = [18446744073709551616]",
                                   "seeds = {start = 99999999999999999999999, count = 2}",
                                   "seeds = {start = 4294967295, count = 2}"])
def test_a_seed_above_the_bound_is_refused_before_any_run(tmp_path, seeds):
    _refused(_sweep(_spec(tmp_path, seeds), tmp_path / "out"), "seeds", str(MAX_SEED))
    assert not (tmp_path / "out" / "results.csv").exists()


GRID_1E9 = "[grid]\n" + "".join(f"camera.{axis} = [{', '.join(str(0.05 + 1e-5 * i) for i in range(1000))}]\n"
                                for axis in ("latency_s", "jitter_s")) + "camera.rate_hz = [" + \
           ", ".join(str(5.0 + 0.01 * i) for i in range(1000)) + "]\n"


@pytest.mark.parametrize("seeds,extra,phrases", [
    ("seeds = 1000000000", "", ("seeds", "1000000000", "100000")),
    ("seeds = {start = 0, count = 1000000000}", "", ("seeds", "1000000000", "100000")),
    ("seeds = 1", GRID_1E9, ("1000000000 cells", "100000")),
    ("seeds = 1", "[random]\nsamples = 1000000000\ncamera.latency_s = [0.05, 0.2]\n", ("random.samples", "100000")),
])
def test_a_count_of_a_billion_is_refused_in_bounded_time_and_memory(tmp_path, seeds, extra, phrases):
    start = time.monotonic()
    with address_space_capped(1 << 30):
        done = _sweep(_spec(tmp_path, seeds, extra), tmp_path / "out")
    _refused(done, *phrases)
    assert time.monotonic() - start < FAST_S


def test_a_billion_seeds_are_refused_by_the_command_in_4_gib(tmp_path):
    _refused(_sweep(_spec(tmp_path, "seeds = 1000000000"), tmp_path / "out", limit_bytes=4 << 30), "seeds")


def test_sweep_help_states_the_bounds_of_its_counts():
    text = _help("sweep")
    assert str(MAX_SEED) in text and "100000 cells" in text


@pytest.mark.parametrize("seeds,phrases", [
    ("seeds = -3", ("seeds", "got -3")),
    ("seeds = 0", ("seeds", "got 0")),
    ("seeds = {start = 0, count = -1}", ("seeds", "count", "-1")),
    ("seeds = [1, 4, 1]", ("seeds", "1", "twice")),
])
def test_a_bad_seeds_key_says_what_is_wrong(tmp_path, seeds, phrases):
    line = _refused(_sweep(_spec(tmp_path, seeds), tmp_path / "out"), *phrases)
    assert "got []" not in line and "same runs as" not in line


@pytest.mark.parametrize("extra,phrases", [
    ("[randomize]\nscene.light_level = [nan, 1.0]\n", ("randomize.scene.light_level", "nan")),
    ("[randomize]\ntwin.tyre_friction = {scale = [0.9, nan]}\n", ("randomize.twin.tyre_friction", "nan")),
    ("[randomize]\nscene.light_level = [0.5, inf]\n", ("randomize.scene.light_level", "inf")),
    ("[randomize]\nseed = -1\nscene.light_level = [0.7, 1.3]\n", ("randomize.seed", "-1")),
    ("[random]\nsamples = 2\nseed = -1\ncamera.latency_s = [0.05, 0.2]\n", ("random.seed", "-1")),
])
def test_a_bad_randomisation_names_its_key(tmp_path, extra, phrases):
    _refused(_sweep(_spec(tmp_path, "seeds = 1", extra), tmp_path / "out"), *phrases)


def test_a_dead_ray_address_fails_in_bounded_time_with_one_line(tmp_path):
    start = time.monotonic()
    _refused(_sweep(_spec(tmp_path, "seeds = 1"), tmp_path / "out", "--address", "127.0.0.1:1", own_process=True),
             "--address 127.0.0.1:1")
    assert time.monotonic() - start < FAST_S


def test_group_by_an_unknown_axis_is_refused_before_the_first_cell(tmp_path):
    _refused(_sweep(_spec(tmp_path, "seeds = 1"), tmp_path / "out", "--group-by", "test,bogus"), "--group-by", "bogus")
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_sweep_folder_another_writer_holds_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".run.lock", "w") as held:  # the lock `twin run` and `twin sweep` take (controller/runfolder.py)
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        _refused(_sweep(_spec(tmp_path, "seeds = 1"), out, "--resume"), str(out), "another")
    assert not (out / "results.csv").exists()


def test_a_results_csv_that_is_not_utf8_is_named(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_bytes(b"cell,test\n\xff\xfe,\x00\n")
    _refused(_sweep(_spec(tmp_path, "seeds = 1"), out, "--resume"), str(out / "results.csv"), "UTF-8")


@pytest.mark.slow
def test_a_torn_middle_line_of_results_csv_is_run_again(tmp_path):
    spec, out = _spec(tmp_path, "seeds = 2"), tmp_path / "out"
    assert _sweep(spec, out, "--workers", "1", timeout=600).returncode == 0
    lines = (out / "results.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    assert len(lines) == 3
    header = lines[0].rstrip("\n").split(",")
    first = next(csv.reader([lines[1]]))
    lines[1] = ",".join(first[:header.index("status") + 1]) + "\n"  # torn after `ok`
    (out / "results.csv").write_text("".join(lines), encoding="utf-8")
    done = _sweep(spec, out, "--resume", "--workers", "1", timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith("2 cells: 1 run (0 failed), 1 already done"), done.stdout
    rows = list(csv.DictReader((out / "results.csv").open(encoding="utf-8")))
    finished = [r for r in rows if r["status"] == "ok" and r["mean_range_m"]]
    assert sorted(r["seed"] for r in finished) == ["0", "1"]


# ---------------------------------------------------------------- reenact, replay-duties

def _path_csv(path: Path, t0_s: float, x_m: float = 0.5) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["t_s", "x_m", "y_m", "yaw_deg", "source"])
        for k in range(30):
            writer.writerow([round(t0_s + 0.1 * k, 3), x_m if k == 7 else 0.5 + 0.01 * k, 0.0, 0.0, "seen"])
    return path


@pytest.mark.parametrize("t0_s,x_m,phrases", [
    (0.0, 1e300, ("x_m", "1e+300", "room")),
    (5.0, 0.5, ("starts at 5", "first frame")),
])
def test_reenact_refuses_a_leader_path_off_the_floor_or_after_the_run_starts(twin_run, tmp_path, t0_s, x_m, phrases):
    leader = _path_csv(tmp_path / "path.csv", t0_s, x_m)
    done = _twin("reenact", str(twin_run), "--leader-path", str(leader), "--out", str(tmp_path / "re"), "--quiet")
    _refused(done, str(leader), *phrases)


def test_reenact_seeds_has_a_stated_bound(twin_run, tmp_path):
    done = _twin("reenact", str(twin_run), "--seeds", "1000000000", "--out", str(tmp_path / "re"), own_process=True)
    assert done.returncode == 2 and "--seeds" in done.stderr and "1000" in done.stderr, done.stderr[-2000:]
    text = _help("reenact")
    assert "at most 1000" in text and str(MAX_SEED) in text


def test_replay_duties_refuses_a_start_outside_the_room(tmp_path):
    done = _twin("replay-duties", LEFT_TURN, "--start", "100,100,0", "--out", str(tmp_path / "o"))
    _refused(done, "--start", "room")
    assert done.stdout == ""


def test_replay_duties_refuses_an_out_that_is_a_file_before_its_work(tmp_path):
    (tmp_path / "file").write_text("", encoding="utf-8")
    done = _twin("replay-duties", LEFT_TURN, "--out", str(tmp_path / "file"))
    _refused(done, "--out", str(tmp_path / "file"))
    assert done.stdout == ""


@pytest.mark.parametrize("command", [("replay-duties", "--seed"), ("calibrate", "--seed")])
def test_a_negative_seed_option_is_named(command, tmp_path):
    source = [LEFT_TURN] if command[0] != "calibrate" else ["--no-runs"]
    done = _twin(command[0], *source, command[1], "-1", "--out", str(tmp_path / "o"))
    assert done.returncode == 2 and "--seed" in done.stderr and "Traceback" not in done.stderr, done.stderr[-2000:]


@pytest.mark.parametrize("command", [("reenact",), ("replay-duties",), ("make-scenario", "--name", "fifo")])
def test_a_fifo_named_telemetry_csv_is_called_what_it_is(twin_run, tmp_path, command):
    run = tmp_path / "run"
    shutil.copytree(twin_run, run)
    (run / "telemetry.csv").unlink()
    os.mkfifo(run / "telemetry.csv")
    out = ["--out", str(tmp_path)] if command[0] == "make-scenario" else ["--out", str(tmp_path / "o")]
    done = _twin(command[0], str(run), *command[1:], *out)
    _refused(done, str(run / "telemetry.csv"), "not a regular file")


# ---------------------------------------------------------------- the car

def test_a_safe_stop_of_a_dry_run_is_one_line_and_exit_code_1(twin_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(twin_run, run)
    rows = list(csv.reader((run / "telemetry.csv").open(encoding="utf-8")))
    rows[5][rows[0].index("t_s")] = "nan"
    with open(run / "telemetry.csv", "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(rows)
    done = subprocess.run([str(BIN / "follower-car"), "run", "--dry-run", "--source", str(run)],
                          capture_output=True, text=True, timeout=FAST_S)
    errors = [line for line in done.stderr.splitlines() if " ERROR " in line]
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    assert len(errors) == 1 and "safe stop" in errors[0] and "nan" in errors[0], done.stderr
    helped = subprocess.run([str(BIN / "follower-car"), "run", "--help"], capture_output=True, text=True, timeout=60)
    assert re.search(r"exit status 1\b[^.]*safe stop", " ".join(helped.stdout.split())), helped.stdout


# ---------------------------------------------------------------- what a user sees

def _on_a_terminal(argv: list[str], env: dict) -> tuple[int, str]:
    """Run ``argv`` with its stderr on a pseudo-terminal of 120 columns; (exit code, what it drew there)."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave, env=env,
                            cwd=REPO)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # EIO: the process closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=FAST_S), b"".join(chunks).decode("utf-8", "replace")


def test_the_run_bar_on_a_terminal_shows_times_without_float_noise(tmp_path):
    env = dict(os.environ, TQDM_MININTERVAL="0")  # every update drawn
    code, drawn = _on_a_terminal([str(BIN / "twin"), "run", "left-turn", "--duration", "5", "--out", str(tmp_path)],
                                 env)
    assert code == 0
    shown = re.findall(r"left-turn:[^\r]*?(\d+\.\d+)/5", drawn)
    assert len(shown) > 5, drawn[:2000]
    assert not [v for v in shown if len(v.split(".")[1]) > 2], shown


def test_reenact_draws_no_bar_when_stderr_is_not_a_terminal(twin_run, tmp_path):
    done = _twin("reenact", str(twin_run), "--out", str(tmp_path / "re"), timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "\r" not in done.stderr and "sim s" not in done.stderr, done.stderr[-2000:]


def test_mediapy_reads_a_runs_video_without_ffmpeg_on_path(tmp_path):
    out = tmp_path / "run"
    assert _twin("run", "straight", "--duration", "1", "--video", "--out", str(out), "--quiet",
                 timeout=300).returncode == 0
    frames = cv2.VideoCapture(str(out / "run.mp4"))
    expected = int(frames.get(cv2.CAP_PROP_FRAME_COUNT))
    frames.release()
    read = ("import sys, mediapy, twin.viz.video\n"
            "print(mediapy.read_video(sys.argv[1]).shape[0])\n")
    env = dict(os.environ, PATH=str(tmp_path / "empty"))  # no ffmpeg on PATH
    done = subprocess.run([sys.executable, "-c", read, str(out / "run.mp4")], capture_output=True, text=True,
                          env=env, timeout=FAST_S, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    assert expected >= 5 and int(done.stdout) == expected


def test_the_one_line_for_users_scripts_reads_a_runs_video(tmp_path):
    out = tmp_path / "run"
    assert _twin("run", "straight", "--duration", "1", "--video", "--out", str(out), "--quiet",
                 timeout=300).returncode == 0
    read = ("import sys, imageio_ffmpeg, mediapy\n"
            "mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())\n"
            "print(mediapy.read_video(sys.argv[1]).shape)\n")
    env = dict(os.environ, PATH=str(tmp_path / "empty"))
    done = subprocess.run([sys.executable, "-c", read, str(out / "run.mp4")], capture_output=True, text=True,
                          env=env, timeout=FAST_S, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().endswith(", 3)")
    documented = (REPO / "docs" / "viewer.md").read_text(encoding="utf-8")
    assert "mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())" in documented


def test_run_help_lists_every_params_and_twin_key_of_set():
    import dataclasses

    from controller.params import preset
    from twin.sim.chassis_params import ChassisParams

    text = _help("run")
    params = preset("paper")
    keys = [f"params.{section.name}.{field.name}" for section in dataclasses.fields(params)
            for field in dataclasses.fields(getattr(params, section.name))]
    keys += [f"twin.{field.name}" for field in dataclasses.fields(ChassisParams)]
    assert len(keys) > 30
    missing = [key for key in keys if key not in text]
    assert not missing, missing


@pytest.mark.slow
def test_make_scenario_writes_the_same_bytes_whichever_blas_kernel_runs(tmp_path):
    """OpenBLAS picks its kernels by CPU; Prescott's are the oldest x86-64 ones: another machine's results."""
    written = []
    for kernel in ("", "Prescott"):
        out = tmp_path / (kernel or "default")
        out.mkdir()
        env = dict(os.environ, OPENBLAS_CORETYPE=kernel) if kernel else dict(os.environ)
        done = _twin("make-scenario", LEFT_TURN, "--name", "lt", "--out", str(out), env=env,
                     timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        written.append([(out / name).read_bytes() for name in ("lt.toml", "lt.leader_path.csv")])
    assert written[0] == written[1]
