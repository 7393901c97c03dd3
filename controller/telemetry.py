"""The per-frame telemetry record, its CSV writer and reader.

Columns are stable (add, never rename) and documented in the README. Floats are
written with ``repr`` (shortest exact round trip), booleans as 1/0, so the same
run gives the same bytes.
"""
from __future__ import annotations

import csv
import io
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np


@dataclass(frozen=True)
class TelemetryRecord:
    """One control step: what the camera saw, what the filter believes, what the motors got."""

    t_s: float
    """Capture time of the frame, s."""
    frame: int
    """Frame counter, from 0."""
    visible: bool
    """The ball was detected (Eq. 10 and the minimum area)."""
    x_px: float
    """Ball column, 0-based (0 when not visible)."""
    area_px: int
    """Eq. 12, mask pixels."""
    range_m: float
    """Eq. 14, raw range (0 when not visible)."""
    angle_deg: float
    """Eq. 13, raw angle (0 when not visible)."""
    kf_range_m: float
    """Filter range after this frame."""
    kf_angle_deg: float
    """Filter angle after this frame."""
    kf_range_rate: float
    """Filter range rate, m/s."""
    kf_angle_rate: float
    """Filter angle rate, deg/s."""
    kf_sigma_range_m: float
    """sqrt(P[0, 0])."""
    kf_sigma_angle_deg: float
    """sqrt(P[1, 1])."""
    duty_left: float
    """Commanded left duty, [0, 1]."""
    duty_right: float
    """Commanded right duty, [0, 1]."""
    kalman_on: bool
    """The filter drove the law (False: the raw measurement did)."""
    y_px: float
    """Ball row, 0-based."""
    area_pct: float
    """Eq. 12, A%."""
    range_sigma_m: float
    """Eq. 15, sigma_r."""
    peak_score: float
    """Eq. 10, p_p."""
    coasting: bool
    """The filter coasted through this frame (filter on, ball not visible)."""
    throttle_duty: float
    """Eq. 21, d_t."""
    command_angle_deg: float
    """Eq. 21, phi_s."""


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(TelemetryRecord))
"""The controller's columns, in file order."""

_KINDS = {f.name: f.type for f in fields(TelemetryRecord)}
TEXT_COLUMNS: frozenset[str] = frozenset(name for name, kind in _KINDS.items() if kind == "str")
"""Columns that hold text: the record's ``str`` fields. Every other column, of the record
or not (a twin's ground truth, the 2019 car's log), must hold numbers or booleans."""
_BOOL_WORDS = {"1": True, "0": False, "true": True, "false": False}
"""Boolean cells: this writer's 1/0, the 2019 car's True/False."""


def format_value(value: Any) -> str:
    """One CSV cell: bools as 1/0, floats with repr, everything else with str."""
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


class TelemetryWriter:
    """CSV writer of telemetry records, optionally with extra columns after the controller's.

    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> with TelemetryWriter(path, extra_columns=("true_range_m",)) as w:
    ...     pass
    >>> open(path).readline().startswith("t_s,frame,visible")
    True
    """

    def __init__(self, path: str | Path, extra_columns: Sequence[str] = (), *, flush_every_row: bool = True) -> None:
        clash = sorted(set(extra_columns) & set(COLUMNS))
        if clash:
            raise ValueError(f"extra column {clash[0]!r} is already a controller column")
        self.path = Path(path)
        self.extra_columns = tuple(extra_columns)
        self.flush_every_row = flush_every_row
        self._file = open(self.path, "w", encoding="utf-8", newline="")
        self._csv = csv.writer(self._file, lineterminator="\n")
        self._csv.writerow(COLUMNS + self.extra_columns)
        self._file.flush()

    def write(self, record: TelemetryRecord, extra: Optional[Mapping[str, Any]] = None) -> None:
        """Append one row; ``extra`` must give exactly the extra columns."""
        extra = extra or {}
        if set(extra) != set(self.extra_columns):
            missing = sorted(set(self.extra_columns) - set(extra))
            unknown = sorted(set(extra) - set(self.extra_columns))
            raise ValueError(f"extra values do not match the columns: missing {missing}, unknown {unknown}")
        row = [format_value(v) for v in astuple(record)]
        row += [format_value(extra[c]) for c in self.extra_columns]
        self._csv.writerow(row)
        if self.flush_every_row:
            self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> "TelemetryWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _BadCell(ValueError):
    """A cell that does not fit its column; ``row`` is its index among the cells."""

    def __init__(self, row: int, message: str) -> None:
        super().__init__(message)
        self.row = row


def _number(cell: str, row: int) -> float:
    try:
        return float(cell)
    except ValueError:
        raise _BadCell(row, f"{cell[:40]!r} is not a number") from None


def _column_array(name: str, cells: Sequence[str]) -> np.ndarray:
    """The cells of one column as an array of the column's kind; ``_BadCell`` on a cell that does not fit."""
    kind = _KINDS.get(name)
    if kind == "str":
        for row, cell in enumerate(cells):
            if "\0" in cell:
                raise _BadCell(row, "NUL byte in text")
        return np.array(cells, dtype=object)
    if kind == "bool" or (kind is None and cells and cells[0].strip().lower() in ("true", "false")):
        flags = [_BOOL_WORDS.get(c.strip().lower()) for c in cells]
        bad = next((row for row, flag in enumerate(flags) if flag is None), None)
        if bad is not None:
            raise _BadCell(bad, f"{cells[bad][:40]!r} is not a boolean (1/0 or true/false)")
        return np.array(flags, dtype=bool)
    values = [_number(c, row) for row, c in enumerate(cells)]
    if kind == "int":
        bad = next((row for row, v in enumerate(values) if not (v.is_integer() and abs(v) <= 2**53)), None)
        if bad is not None:
            raise _BadCell(bad, f"{cells[bad][:40]!r} is not a whole number")
        return np.array(values, dtype=np.float64).astype(np.int64)
    return np.array(values, dtype=np.float64)


def read_telemetry(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a telemetry CSV as arrays (bool, int64, float64, or object for ``TEXT_COLUMNS``).

    A file that is not UTF-8, empty, ragged, or with a cell that does not fit its column
    raises ``ValueError`` ``path:line: ...``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text; expected a telemetry CSV") from None
    return parse_telemetry(text, str(path))


def parse_telemetry(text: str, source: str = "telemetry") -> dict[str, np.ndarray]:
    """Columns of telemetry CSV text; ``ValueError`` ``source:line: ...`` on a ragged row or a bad cell.

    Text columns are only the record's ``str`` fields (``TEXT_COLUMNS``); a cell of any
    other column that is not a number (or a boolean, in a boolean column) is refused,
    NUL bytes included.
    """
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        raise ValueError(f"{source}: empty telemetry file: no header")
    body, lines = [], []
    for row in reader:
        if len(row) != len(header):
            raise ValueError(f"{source}:{reader.line_num}: {len(row)} cells, header has {len(header)}")
        body.append(row)
        lines.append(reader.line_num)
    columns = {}
    for j, name in enumerate(header):
        try:
            columns[name] = _column_array(name, [row[j] for row in body])
        except _BadCell as bad:
            raise ValueError(f"{source}:{lines[bad.row]}: column {name!r}: {bad}") from None
    return columns


def records_to_columns(records: Iterable[TelemetryRecord]) -> dict[str, np.ndarray]:
    """The same columns as ``read_telemetry`` gives, from records in memory."""
    records = list(records)
    return {name: _column_array(name, [format_value(getattr(r, name)) for r in records]) for name in COLUMNS}

