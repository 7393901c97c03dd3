"""The sweep's benchmark: 2 workers against 1 on the same 40 cells, Ray's start-up apart; optionally the fig5 spec.

    python -m twin.sweep_bench            # the 40-cell sweep with 1 and 2 workers
    python -m twin.sweep_bench --fig5     # also sweeps/fig5_claims.toml (250 runs)
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from twin.bench import _row
from twin.results import read_results
from twin.sweep import run_sweep
from twin.sweep_spec import build_spec, load_spec

CELLS = 40
FIG5_SPEC = Path(__file__).resolve().parents[1] / "sweeps" / "fig5_claims.toml"
BENCH_SPEC = {"name": "bench", "seeds": CELLS, "duration_s": 5.0, "test": [{"scenario": "left-turn"}]}


def _mean_loop_s(out_dir: Path) -> float:
    """Mean ``wall_s`` of a sweep's runs: the closed loop alone, longer when the workers share a core."""
    walls = read_results(out_dir).column("wall_s").to_pylist()
    return sum(walls) / len(walls)


def main(argv: list[str] | None = None) -> None:
    """Print the sweep benchmark table."""
    argv = sys.argv[1:] if argv is None else argv
    spec = build_spec(BENCH_SPEC)
    with tempfile.TemporaryDirectory() as tmp:
        one = run_sweep(spec, Path(tmp) / "one", workers=1)
        two = run_sweep(spec, Path(tmp) / "two", workers=2)
        lines = [_row("sweep", "value", "target"), _row("-" * 50, "-" * 14, "-" * 22),
                 _row(f"{CELLS} cells (5 s left turn), 1 worker", f"{one.wall_s:.1f} s", ""),
                 _row(f"{CELLS} cells, 2 workers", f"{two.wall_s:.1f} s", ""),
                 _row("speed-up, 2 workers against 1", f"{one.wall_s / two.wall_s:.2f}x", ">= 1.8x on 2 cores"),
                 _row("Ray start-up (local cluster), 1 / 2 workers", f"{one.ray_start_s:.1f} / {two.ray_start_s:.1f} s", ""),
                 _row("closed loop per cell, 1 / 2 workers (machine load)",
                      f"{_mean_loop_s(Path(tmp) / 'one'):.2f} / {_mean_loop_s(Path(tmp) / 'two'):.2f} s", "equal when 2 cores are free")]
        if "--fig5" in argv:
            start = time.perf_counter()
            fig5 = run_sweep(load_spec(FIG5_SPEC), Path(tmp) / "fig5")
            lines.append(_row(f"fig5 claims spec, {fig5.cells} runs, {fig5.workers} workers",
                              f"{time.perf_counter() - start:.0f} s", "< 600 s"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
