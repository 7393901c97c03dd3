"""The sweep's benchmark: 2 workers against 1 on the same 40 cells (Ray's start-up apart), kill -9 and
--resume against the uninterrupted table; optionally the fig5 spec.

    python -m benchmarks.sweep            # the 40-cell sweep with 1 and 2 workers, then killed and resumed
    python -m benchmarks.sweep --fig5     # also sweeps/fig5_claims.toml (250 runs)
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads (the Ray workers inherit MUJOCO_GL)

from benchmarks.table import publish, table_head, table_row  # noqa: E402
from twin.sweep.ray_sweep import run_sweep  # noqa: E402
from twin.sweep.results import CSV_NAME, read_results, reproducible  # noqa: E402
from twin.sweep.spec import load_spec  # noqa: E402

CELLS = 40
REPEATS = 2
"""Sweeps of each kind, alternating 1 and 2 workers so that both meet the same machine; the best counts."""
CELL_S = 10.0
"""Each cell is the whole 10 s left turn: with 5 s cells the driver's per-cell work (a row appended and
fsynced, Ray's messages) weighs enough on 2 cores to hold 2 workers at 1.2-1.65x (measured 2026-12-14)."""
KILL_AFTER = 15
"""Rows in results.csv when the killed sweep gets its kill -9."""
FIG5_SPEC = Path(__file__).resolve().parents[1] / "sweeps" / "fig5_claims.toml"
BENCH_SPEC = f'name = "bench"\nseeds = {CELLS}\nduration_s = {CELL_S}\n[[test]]\nscenario = "left-turn"\n'


def _mean_loop_s(out_dir: Path) -> float:
    """Mean ``wall_s`` of a sweep's runs: the closed loop alone, longer when the workers share a core."""
    walls = read_results(out_dir).column("wall_s").to_pylist()
    return sum(walls) / len(walls)


def _killed_and_resumed(spec_path: Path, out_dir: Path) -> None:
    """Sweep in a child process, kill -9 its process group after KILL_AFTER rows, then --resume here."""
    child = subprocess.Popen([sys.executable, "-m", "cli", "sweep", str(spec_path), "--out", str(out_dir),
                              "--workers", "2", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    try:
        csv_path = out_dir / CSV_NAME
        while child.poll() is None and not (csv_path.exists() and csv_path.read_text().count("\n") > KILL_AFTER):
            time.sleep(0.05)
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)
        child.wait()
    run_sweep(load_spec(spec_path), out_dir, workers=2, resume=True)


def main(argv: list[str] | None = None) -> None:
    """Print the sweep benchmark table."""
    argv = sys.argv[1:] if argv is None else argv
    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "bench.toml"
        spec_path.write_text(BENCH_SPEC)
        spec = load_spec(spec_path)
        runs: dict[int, list] = {1: [], 2: []}
        for i in range(REPEATS):
            for workers in (1, 2):
                out = Path(tmp) / f"w{workers}-{i}"
                runs[workers].append((run_sweep(spec, out, workers=workers), out))
        (one, one_dir), (two, two_dir) = (min(runs[w], key=lambda r: r[0].wall_s) for w in (1, 2))
        _killed_and_resumed(spec_path, Path(tmp) / "killed")
        same = reproducible(read_results(Path(tmp) / "killed")) == reproducible(read_results(two_dir))
        lines = [*table_head("sweep", "same run"),
                 table_row(f"{CELLS} cells ({CELL_S:g} s left turn), 1 worker, best of {REPEATS}",
                           f"{one.wall_s:.1f} s", "", ""),
                 table_row(f"{CELLS} cells, 2 workers", f"{two.wall_s:.1f} s", "", ""),
                 table_row("speed-up, 2 workers against 1", f"{one.wall_s / two.wall_s:.2f}x",
                           "1 worker", ">= 1.8x on 2 cores"),
                 table_row("Ray and actors start-up, 1 / 2 workers",
                           f"{one.ray_start_s:.1f} / {two.ray_start_s:.1f} s", "", ""),
                 table_row("closed loop per cell, 1 / 2 workers (machine load)",
                      f"{_mean_loop_s(one_dir):.2f} / {_mean_loop_s(two_dir):.2f} s", "",
                      "equal when 2 cores are free"),
                 table_row(f"kill -9 after {KILL_AFTER} rows, --resume: same table",
                           "yes" if same else "NO", "uninterrupted", "yes")]
        if "--fig5" in argv:
            start = time.perf_counter()
            fig5 = run_sweep(load_spec(FIG5_SPEC), Path(tmp) / "fig5")
            lines.append(table_row(f"fig5 claims spec, {fig5.cells} runs, {fig5.workers} workers",
                              f"{time.perf_counter() - start:.0f} s", "", "< 600 s"))
    publish("sweep", "\n".join(lines))


if __name__ == "__main__":
    main()
