"""``twin sweep``: the cells of a spec run on Ray actors, each result appended as its cell finishes.

``ray.init()`` starts a local cluster with one worker per core (``workers`` caps it);
``address="auto"`` or ``"HOST:PORT"`` joins a running cluster (``ray start --head`` on one machine,
``ray start --address HEAD:PORT`` on the others), every machine with this package installed.
One ``CellRunner`` actor (``twin.sweep.worker``) per worker picks the OpenGL backend, imports MuJoCo and keeps its
process, caches and EGL context for all its cells. A cell is ``twin.run.run`` of
``twin.sweep.run_axes.run_config(cell.axes)``, exactly what ``twin run`` makes of the same choices; its
folder (``runs/KEY/``: telemetry.csv, summary.json) is kept with ``keep_runs`` or when it fails.
A cell that raises is a ``failed`` row with its error; a worker that dies is replaced and its
cell retried on a new one (``MAX_ATTEMPTS`` runs in all) before the cell is recorded as failed.
"""
from __future__ import annotations

import logging
import os
import socket
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from controller.runfolder import RunFolder
from twin.sim.limits import CONNECT_TIMEOUT_S
from twin.sweep.results import ResultsStore, axis_type, columns_for
from twin.sweep.spec import Cell, SweepSpec
from twin.sweep.worker import CellRunner, cell_row, first_line

MAX_ATTEMPTS = 2
"""Runs of a cell whose worker dies before it is recorded as failed."""
RUNS_DIR = "runs"


@dataclass(frozen=True)
class SweepReport:
    cells: int
    ran: int
    skipped: int
    failed: int
    workers: int
    ray_start_s: float
    """``ray.init`` and the actors' start (their processes, imports and OpenGL backend)."""
    wall_s: float
    """From the first cell submitted to the last row written (the start-up not included)."""


def _progress_bar(total: int, done: int, name: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="run", desc=name, disable=not enabled, file=sys.stderr,
                smoothing=0.1)


def _start_ray(address: Optional[str], workers: Optional[int]) -> tuple[int, float]:
    """Start or join Ray; (workers to use, seconds it took)."""
    import ray

    start = time.perf_counter()
    if address is None:
        os.environ.setdefault("RAY_worker_niceness", "0")  # Ray nices workers to 15: as twin run, unless told
        ray.init(address="local", num_cpus=workers or os.cpu_count(), include_dashboard=False, log_to_driver=False,
                 logging_level=logging.WARNING)
    else:
        _check_answers(address)
        os.environ.setdefault("RAY_gcs_server_port_wait_time_s", "1")  # one try to reach its GCS, not 20 (~40 s each)
        try:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, ValueError, RuntimeError) as err:
            raise ValueError(f"--address {address}: cannot join the Ray cluster ({first_line(err)})") from None
    cpus = int(ray.cluster_resources().get("CPU", 1))
    return max(1, min(workers or cpus, cpus)), time.perf_counter() - start


def _check_answers(address: str) -> None:
    """``ValueError`` within ``CONNECT_TIMEOUT_S`` when nothing takes a connection at ``address``'s HOST:PORT
    (``auto`` is Ray's to resolve)."""
    host, sep, port = address.split("://", 1)[-1].rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as err:
        reason = "no answer" if isinstance(err, TimeoutError) else err.strerror or str(err)
        raise ValueError(f"--address {address}: nothing answers there ({reason} within {CONNECT_TIMEOUT_S:g} s); "
                         "start the head with `ray start --head`, or check HOST:PORT") from None


def spec_columns(spec: SweepSpec) -> dict[str, type]:
    """The columns of ``spec``'s results table (``twin.sweep.results.columns_for`` of its cells' axes)."""
    names = list(dict.fromkeys(n for c in spec.cells for n in c.axes))
    return columns_for({n: axis_type(c.axes.get(n) for c in spec.cells) for n in names})


def run_sweep(spec: SweepSpec, out_dir: Path, *, address: Optional[str] = None, workers: Optional[int] = None,
              resume: bool = False, keep_runs: bool = False, progress: bool = False) -> SweepReport:
    """Run the cells of ``spec`` not yet in ``out_dir``'s results, rows written as cells finish; the folder is
    locked as ``twin run`` locks a run folder (``controller.runfolder``), so a second sweep into it is refused."""
    with RunFolder(out_dir, mark=False):
        return _run_sweep(spec, out_dir, address, workers, resume, keep_runs, progress)


def _run_sweep(spec: SweepSpec, out_dir: Path, address: Optional[str], workers: Optional[int], resume: bool,
               keep_runs: bool, progress: bool) -> SweepReport:
    import ray
    from ray.exceptions import RayActorError, RayError

    if workers is not None and workers < 1:
        raise ValueError(f"--workers: must be >= 1, got {workers}")
    store = ResultsStore(out_dir, spec_columns(spec), resume=resume)
    done = store.done_keys
    todo = deque((cell, 1) for cell in spec.cells if cell.key not in done)
    skipped = len(spec.cells) - len(todo)
    if not todo:
        store.write_parquet()
        return SweepReport(len(spec.cells), 0, skipped, 0, 0, 0.0, 0.0)
    n_workers, ray_start_s = _start_ray(address, workers)
    failed = 0
    try:
        remote = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(CellRunner)
        runs_dir = str((Path(out_dir) / RUNS_DIR).resolve())
        start = time.perf_counter()
        actors = [remote.remote(runs_dir, keep_runs) for _ in range(min(n_workers, len(todo)))]
        ray.get([actor.ready.remote() for actor in actors])
        ray_start_s += time.perf_counter() - start
        start = time.perf_counter()
        in_flight: dict[Any, tuple[int, Cell, int]] = {}

        def submit(actor: int) -> None:
            cell, attempt = todo.popleft()
            in_flight[actors[actor].run_cell.remote(cell)] = (actor, cell, attempt)

        for actor in range(len(actors)):
            submit(actor)
        with _progress_bar(len(spec.cells), skipped, spec.name, progress) as bar:
            while in_flight:
                (ref,), _ = ray.wait(list(in_flight), num_returns=1)
                actor, cell, attempt = in_flight.pop(ref)
                try:
                    row = ray.get(ref)
                except RayActorError as err:  # the worker died: a new one takes its place
                    ray.kill(actors[actor], no_restart=True)
                    actors[actor] = remote.remote(runs_dir, keep_runs)
                    if attempt < MAX_ATTEMPTS:
                        todo.appendleft((cell, attempt + 1))
                        submit(actor)
                        continue
                    row = {**cell_row(cell), "status": "failed",
                           "error": f"the worker died {attempt} times: {first_line(err)}"}
                except RayError as err:  # anything else Ray reports about the task: the cell failed
                    row = {**cell_row(cell), "status": "failed", "error": first_line(err)}
                row["attempts"] = attempt
                failed += row["status"] != "ok"
                store.add(row)
                bar.update(1)
                if todo:
                    submit(actor)
        wall_s = time.perf_counter() - start
    finally:  # Ray is shut down even when the table cannot be written
        try:
            store.write_parquet()
        finally:
            ray.shutdown()
    return SweepReport(len(spec.cells), len(spec.cells) - skipped, skipped, failed, len(actors), ray_start_s, wall_s)
