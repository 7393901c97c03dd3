"""A sweep's results table: ``results.csv`` appended row by row, ``results.parquet`` rewritten whole.

One row per finished cell: where it comes from in the spec (``cell``, ``test``, ``sample``), its
``key``, ``status`` (``ok`` or ``failed``) and ``error``, its axes, the run's summary numbers and
outcomes (``twin.run_summary``, ``twin.run_outcomes``), and the versions that made it. Each row is
flushed and synced to ``results.csv`` when its cell finishes, so a ``kill -9`` loses only the cells
in flight; ``results.parquet`` (sorted by ``cell``) is rewritten at most every
``PARQUET_EVERY_S`` and at the end, through a temporary file renamed over the old one, so it is
never torn. ``ResultsStore(resume=True)``
reads ``results.csv`` back (a line torn by a kill, the last or another, is dropped: its cell runs again) and
reports the keys already done.

CSV cells: ``true``/``false``, numbers as Python writes them (``nan`` too), empty for none.
"""
from __future__ import annotations

import csv
import io
import math
import os
import time
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional

import pyarrow as pa
import pyarrow.parquet as pq

from controller.runfolder import part_path
from controller.tomlfile import brief, read_text_file
from twin.run_outcomes import OUTCOMES

CSV_NAME, PARQUET_NAME = "results.csv", "results.parquet"
META_COLUMNS = {"cell": int, "test": str, "sample": int, "key": str, "status": str, "error": str,
                "attempts": int, "worker": str}
SUMMARY_COLUMNS = {
    "frames": int, "mean_range_m": float, "rms_range_error_m": float, "rms_angle_deg": float,
    "visible_fraction": float, "longest_blind_s": float, "lost_at_end": bool, "kf_rms_range_error_m": float,
    "kf_rms_angle_error_deg": float, "mean_measured_range_m": float,
    **{name: (bool if name in ("lost_once", "found_again", "bumped") else float) for name in OUTCOMES},
    "wall_s": float, "realtime_factor": float,
}
"""The numbers of ``summary.json`` and ``twin.run_outcomes`` a row keeps (others a summary has are left out)."""
VERSION_COLUMNS = {"version_follower_twin": str, "version_mujoco": str, "version_ray": str}
HOW_RUN_COLUMNS = ("wall_s", "realtime_factor", "worker", "attempts")
"""Columns that say how a sweep ran (clock, process, retries), not what it ran: they differ between two
sweeps of the same spec, everything else is reproducible."""
PARQUET_EVERY_S = 2.0
MAX_CSV_BYTES = 256 << 20
"""A results.csv of ``MAX_CELLS`` rows is about 100 MB; a larger one is refused unread."""
_ARROW = {int: pa.int64(), float: pa.float64(), bool: pa.bool_(), str: pa.string()}


def axis_type(values: Iterable[Any]) -> type:
    """The column type of an axis' values: bool, int, float (numbers mixed) or str."""
    values = [v for v in values if v is not None]
    if values and all(isinstance(v, bool) for v in values):
        return bool
    if values and all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return int
    if values and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return float
    return str


def columns_for(axes: Mapping[str, type]) -> dict[str, type]:
    """The table's columns, in order, for a sweep over ``axes`` (name -> type)."""
    return {**META_COLUMNS, **axes, **SUMMARY_COLUMNS, **VERSION_COLUMNS}


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse(text: str, kind: type) -> Any:
    """One CSV cell as ``kind``; ``ValueError`` when it is none (a bool is ``true`` or ``false``, an int fits int64)."""
    if text == "":
        return None
    if kind is bool:
        if text not in ("true", "false"):
            raise ValueError(f"{brief(text)} is not true or false")
        return text == "true"
    value = kind(text)
    if kind is int and not -2 ** 63 <= value < 2 ** 63:
        raise ValueError(f"{brief(text)} does not fit a 64-bit integer")
    return value


def _typed(value: Any, kind: type) -> Any:
    if value is None:
        return None
    if kind is float:
        return float(value)
    if kind is str:
        return str(value)
    return value


class ResultsStore:
    """The results of one sweep folder."""

    def __init__(self, out_dir: Path, columns: Mapping[str, type], *, resume: bool) -> None:
        self.out_dir = Path(out_dir)
        self.columns = dict(columns)
        self.csv_path, self.parquet_path = self.out_dir / CSV_NAME, self.out_dir / PARQUET_NAME
        self.rows: list[dict[str, Any]] = []
        self._parquet_s = -math.inf
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if self.csv_path.exists() and not resume:
            raise ValueError(f"{self.csv_path} exists: pass --resume to continue that sweep, or another --out")
        if self.csv_path.exists():
            self.rows = self._read()
        else:
            self._write_text(",".join(self.columns) + "\n", "w")

    def _read(self) -> list[dict[str, Any]]:
        """The finished cells of results.csv. A line torn by a kill (fewer cells than the header: the last line,
        or any other) is no finished cell: it is dropped from the file, and its cell runs again."""
        text = read_text_file(self.csv_path, "sweep results", MAX_CSV_BYTES, expected="a sweep's results.csv")
        header, *lines = text[:text.rfind("\n") + 1].splitlines(keepends=True) or [""]
        if next(csv.reader([header]), None) != list(self.columns):
            raise ValueError(f"{self.csv_path}: its columns are not this spec's (another spec wrote it); "
                             "use another --out")
        rows, kept = [], [header]
        for number, line in enumerate(lines, start=2):
            cells = next(csv.reader([line]), [])
            if len(cells) < len(self.columns):
                continue
            rows.append(self._row(cells, number))
            kept.append(line)
        if "".join(kept) != text:  # rewritten whole, under its temporary name renamed over it
            part = part_path(self.csv_path)
            self._write_text("".join(kept), "w", part)
            os.replace(part, self.csv_path)
        return rows

    def _row(self, cells: list[str], number: int) -> dict[str, Any]:
        """Line ``number`` of results.csv as a row; ``ValueError`` naming the file, the line and the column."""
        if len(cells) != len(self.columns):
            raise ValueError(f"{self.csv_path}:{number}: {len(cells)} cells, the header has {len(self.columns)}")
        row = {}
        for (name, kind), cell in zip(self.columns.items(), cells):
            try:
                row[name] = _parse(cell, kind)
            except ValueError as err:
                raise ValueError(f"{self.csv_path}:{number}: column {name!r}: {err}") from None
        if row["status"] not in ("ok", "failed") or not row["key"] or row["cell"] is None or row["cell"] < 0:
            raise ValueError(f"{self.csv_path}:{number}: expected a cell >= 0, a key and the status ok or failed")
        return row

    def _write_text(self, text: str, mode: str, path: Optional[Path] = None) -> None:
        with open(path or self.csv_path, mode, encoding="utf-8", newline="") as file:
            file.write(text)
            file.flush()
            os.fsync(file.fileno())

    @property
    def done_keys(self) -> set[str]:
        return {row["key"] for row in self.rows}

    def add(self, row: Mapping[str, Any]) -> None:
        """Append one cell's row (missing columns empty) to results.csv; results.parquet if it is due."""
        unknown = sorted(set(row) - set(self.columns))
        if unknown:
            raise ValueError(f"result row has columns the table lacks: {unknown}")
        typed = {name: _typed(row.get(name), kind) for name, kind in self.columns.items()}
        line = io.StringIO()
        csv.writer(line, lineterminator="\n").writerow([_format(typed[name]) for name in self.columns])
        self._write_text(line.getvalue(), "a")
        self.rows.append(typed)
        if time.monotonic() - self._parquet_s >= PARQUET_EVERY_S:
            self.write_parquet()

    def table(self) -> pa.Table:
        """All rows, sorted by ``cell``."""
        rows = sorted(self.rows, key=lambda r: r["cell"])
        schema = pa.schema([(name, _ARROW[kind]) for name, kind in self.columns.items()])
        return pa.Table.from_pylist(rows, schema=schema)

    def write_parquet(self) -> None:
        """Write results.parquet now (all rows so far)."""
        self._parquet_s = time.monotonic()
        temporary = self.parquet_path.with_suffix(".parquet.tmp")
        pq.write_table(self.table(), temporary)
        os.replace(temporary, self.parquet_path)


def read_results(out_dir: Path) -> pa.Table:
    """A sweep folder's results.parquet; ``ValueError`` when there is none."""
    path = Path(out_dir) / PARQUET_NAME
    if not path.is_file():
        raise ValueError(f"{path}: no results (run twin sweep first)")
    return pq.read_table(path)


def reproducible(table: pa.Table, drop: Optional[Iterable[str]] = HOW_RUN_COLUMNS) -> list[dict[str, Any]]:
    """The rows without ``HOW_RUN_COLUMNS``: equal for two sweeps of the same spec."""
    return table.drop_columns([c for c in (drop or ()) if c in table.column_names]).to_pylist()
