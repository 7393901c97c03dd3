"""A sweep's worker: runs cells one after another in one process (a Ray actor, or in-process).

Ray imports this module on each worker before the actor starts, so it imports nothing that loads
MuJoCo at its top: ``CellRunner`` chooses the worker machine's OpenGL backend first
(``twin.sim.gl.choose_backend``), then imports the closed loop. MuJoCo reads ``MUJOCO_GL`` once, when
it is first imported.
"""
from __future__ import annotations

import os
import shutil
import socket
import traceback
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from twin.sweep.spec import Cell

ERROR_NAME = "error.txt"
"""A failed cell's traceback, in its ``runs/KEY/`` folder."""


def _versions() -> dict[str, str]:
    import mujoco
    import ray

    return {"version_follower_twin": metadata.version("follower-twin"), "version_mujoco": mujoco.__version__,
            "version_ray": ray.__version__}


def first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")


def cell_row(cell: Cell) -> dict[str, Any]:
    """The columns of a cell's row that the spec decides."""
    return {"cell": cell.index, "test": cell.test, "sample": cell.sample, "key": cell.key, **cell.axes}


class CellRunner:
    """Runs cells one after another in one process (a Ray actor, or in-process)."""

    def __init__(self, runs_dir: str, keep_runs: bool) -> None:
        from twin.sim.gl import choose_backend

        choose_backend()  # on this worker's machine, before MuJoCo loads
        from twin.run import run

        self._run = run
        self.runs_dir = Path(runs_dir)
        self.keep_runs = keep_runs
        self.worker = f"{socket.gethostname()}:{os.getpid()}"
        self.versions = _versions()

    def ready(self) -> str:
        """Returns once the actor is up (its imports done): the worker's name."""
        return self.worker

    def run_cell(self, cell: Cell) -> dict[str, Any]:
        """The cell's row: its summary and outcomes, or ``failed`` with the error."""
        from twin.run_outcomes import outcomes
        from twin.sweep.results import SUMMARY_COLUMNS
        from twin.sweep.run_axes import run_config

        row = {**cell_row(cell), "worker": self.worker, **self.versions}
        out_dir = self.runs_dir / cell.key
        try:
            result = self._run(run_config(cell.axes), out_dir)
            numbers = {**result.summary, **outcomes(result.columns)}
            row.update(status="ok", **{k: numbers.get(k) for k in SUMMARY_COLUMNS})
        except Exception as err:  # recorded in the row; the folder keeps the whole traceback for a look
            row.update(status="failed", error=first_line(err))
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / ERROR_NAME).write_text(traceback.format_exc(), encoding="utf-8")
            return row
        if not self.keep_runs:
            shutil.rmtree(out_dir, ignore_errors=True)
        return row
