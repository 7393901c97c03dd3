"""twin/sweep/ray_sweep.py on Ray: a local 2-worker sweep with a dead worker,
its runs equal to `twin run`'s; kill -9 and
--resume on a cluster of a head on 127.0.0.1."""
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from cli import main
from twin.sweep.results import reproducible
from twin.sweep.spec import load_spec

SPEC = """
name = "small"
seeds = 2
duration_s = 2.0
[[test]]
name = "on"
scenario = "straight"
[[test]]
name = "off-faulty"
scenario = "straight"
kalman = false
fault.drop_probability = 0.2
fault.stall_start_s = 0.8
fault.stall_duration_s = 0.4
[[test]]
name = "too-short"
scenario = "straight"
duration_s = 0.01
[randomize]
seed = 3
scene.light_level = [0.7, 1.3]
camera.latency_s = [0.05, 0.15]
"""


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "small.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def swept(spec_path, tmp_path_factory) -> Path:
    """The sweep, one of its workers killed (by its pid) once the first row is in."""
    out = tmp_path_factory.mktemp("sweep") / "out"
    killed = []

    def kill_a_worker() -> None:
        end = time.monotonic() + 120
        while time.monotonic() < end and not _rows(out / "results.csv"):
            time.sleep(0.02)
        if _rows(out / "results.csv"):
            pid = int(_rows(out / "results.csv")[0]["worker"].rsplit(":", 1)[1])
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    watcher = threading.Thread(target=kill_a_worker, daemon=True)
    watcher.start()
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "2", "--keep-runs", "--quiet"]) == 0
    watcher.join()
    assert killed
    return out


def test_a_two_worker_sweep_records_every_cell_and_the_failed_one_with_its_error(swept, spec_path):
    rows = pq.read_table(swept / "results.parquet").to_pylist()
    spec = load_spec(spec_path)
    assert [r["key"] for r in rows] == [c.key for c in spec.cells] and len(rows) == 6
    failed = [r for r in rows if r["status"] == "failed"]
    assert [r["test"] for r in failed] == ["too-short"] * 2
    assert all("shorter than the first frame interval" in r["error"] for r in failed)
    assert all("shorter than the first frame interval" in (swept / "runs" / r["key"] / "error.txt").read_text()
               for r in failed)  # kept for a look, with the traceback
    ok = [r for r in rows if r["status"] == "ok"]
    assert len({r["worker"] for r in rows}) == 3  # both actors ran cells, one of them restarted
    retried = [r for r in rows if r["attempts"] == 2]
    assert len(retried) == 1 and retried[0]["status"] == "ok"  # its worker died, the cell ran again
    for row in ok:
        summary = json.loads((swept / "runs" / row["key"] / "summary.json").read_text())
        assert row["mean_range_m"] == summary["mean_range_m"] and row["frames"] == summary["frames"]
        assert row["scene.light_level"] != 1.0 and 0.7 <= row["scene.light_level"] <= 1.3
    csv_lines = (swept / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(rows)
    md = (swept / "summary.md").read_text()
    assert "## by test" in md and "| on | 2 |" in md and (swept / "plots" / "test.png").is_file()


def _run_args(axes: dict) -> list[str]:
    args = ["run", axes["scenario"], "--seed", str(axes["seed"]), "--duration", str(axes["duration_s"]),
            "--preset", axes["preset"]]
    args += [] if axes["kalman"] else ["--no-kalman"]
    for name, value in axes.items():
        if "." in name:
            args += ["--set", f"{name}={json.dumps(value)}"]
    return args


def test_a_cells_telemetry_is_byte_identical_to_twin_run_of_its_config(swept, spec_path, tmp_path):
    cells = [c for c in load_spec(spec_path).cells if c.test == "off-faulty"][:1]
    for cell in cells:
        assert main(_run_args(cell.axes) + ["--out", str(tmp_path / cell.key), "--quiet"]) == 0
        ours = (swept / "runs" / cell.key / "telemetry.csv").read_bytes()
        assert ours == (tmp_path / cell.key / "telemetry.csv").read_bytes()
        header = ours.splitlines()[0].decode()
        assert "fault_dropped_frames" in header  # the faults show in the telemetry


def _rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    lines = path.read_text().splitlines(keepends=True)
    return list(csv.DictReader(line for line in lines if line.endswith("\n")))


def _wait_for(path: Path, proc: subprocess.Popen, done, timeout_s: float = 90.0) -> list[dict]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        rows = _rows(path)
        if done(rows):
            return rows
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended early: {proc.stderr.read().decode()[-500:]}")
        time.sleep(0.05)
    pytest.fail(f"{path} did not get the rows expected in {timeout_s} s")


def _kill_group(proc: subprocess.Popen, sig: int = signal.SIGKILL) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


def test_kill_9_then_resume_on_a_cluster_gives_the_uninterrupted_table(head, swept, spec_path, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "cli", "sweep", str(spec_path), "--out", str(out),
                             "--address", head, "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        _wait_for(out / "results.csv", proc, lambda rows: len(rows) >= 2)
    finally:
        _kill_group(proc)  # the driver; the cluster lives on
        proc.wait(timeout=30)
    done = len(_rows(out / "results.csv"))
    assert 2 <= done < 6
    with open(out / "results.csv", "a") as file:  # a row torn by the kill
        file.write("7,on,0,abc")
    assert main(["sweep", str(spec_path), "--out", str(out), "--address", head, "--resume", "--quiet"]) == 0
    resumed = pq.read_table(out / "results.parquet")
    assert reproducible(resumed) == reproducible(pq.read_table(swept / "results.parquet"))
    assert len(_rows(out / "results.csv")) == 6
    assert {r["worker"] for r in resumed.to_pylist()}.isdisjoint({r["worker"] for r in _rows(swept / "results.csv")})


def test_an_existing_sweep_needs_resume(swept, spec_path, capfd):
    assert main(["sweep", str(spec_path), "--out", str(swept), "--quiet"]) == 2
    assert "pass --resume" in capfd.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def head():
    """A Ray head on 127.0.0.1 (``ray start --head --block``), stopped by its process group (not ``ray stop``,
    which would stop every Ray cluster of the user)."""
    port = _free_port()
    ray = Path(sys.executable).with_name("ray")
    proc = subprocess.Popen([str(ray), "start", "--head", "--port", str(port), "--node-ip-address", "127.0.0.1",
                             "--num-cpus", "2", "--include-dashboard=false", "--disable-usage-stats", "--block"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        end = time.monotonic() + 60
        while subprocess.run([str(ray), "status", "--address", f"127.0.0.1:{port}"],
                             capture_output=True).returncode != 0:
            assert time.monotonic() < end and proc.poll() is None, "the Ray head did not come up"
            time.sleep(0.5)
        yield f"127.0.0.1:{port}"
    finally:
        _kill_group(proc, signal.SIGTERM)
        try:
            proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            pass
        _kill_group(proc)
        proc.wait(timeout=15)


def test_a_worker_chooses_its_opengl_backend_before_anything_loads_mujoco():
    """Ray imports the actor's module on the worker before the actor starts; MuJoCo reads MUJOCO_GL once,
    at its import, so that module must not load it (on a machine whose environment has no MUJOCO_GL)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    code = ("import sys, twin.sweep.worker as w; loaded = 'mujoco' in sys.modules; "
            "w.CellRunner('runs', False); import os; print(loaded, os.environ.get('MUJOCO_GL'))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    loaded, backend = out.split()
    assert loaded == "False" and backend in ("egl", "osmesa", "disable")
