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
    stop_reason: str
    """Why the step commanded a stop: "" (the law steered), ``coast_limit``, ``no_ball``, ``not_finite``."""


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(TelemetryRecord))
"""The controller's columns, in file order."""

_BOOL_COLUMNS = frozenset(f.name for f in fields(TelemetryRecord) if f.type == "bool")
_INT_COLUMNS = frozenset(f.name for f in fields(TelemetryRecord) if f.type == "int")
TEXT_COLUMNS = frozenset(f.name for f in fields(TelemetryRecord) if f.type == "str")
"""Columns of short words, read as text."""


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


def _column_array(name: str, cells: list[str]) -> np.ndarray:
    if name in _BOOL_COLUMNS:
        return np.array([c.strip().lower() in ("1", "true") for c in cells], dtype=bool)
    if name in _INT_COLUMNS:
        return np.array([int(float(c)) for c in cells], dtype=np.int64)
    if name in TEXT_COLUMNS:
        return np.array(cells, dtype=object)
    try:
        return np.array([float(c) for c in cells], dtype=np.float64)
    except ValueError:
        return np.array(cells, dtype=object)


def read_telemetry(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a telemetry CSV as arrays (bool, int64, float64, or object for text).

    A file that is not UTF-8, empty or ragged raises ``ValueError`` starting with its path.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text; expected a telemetry CSV") from None
    try:
        return parse_telemetry(text)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def parse_telemetry(text: str) -> dict[str, np.ndarray]:
    """Columns of telemetry CSV text; raises ``ValueError`` on a ragged file."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ValueError("empty telemetry file: no header")
    header, body = rows[0], rows[1:]
    for i, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ValueError(f"telemetry line {i}: {len(row)} cells, header has {len(header)}")
    return {name: _column_array(name, [row[j] for row in body]) for j, name in enumerate(header)}


def records_to_columns(records: Iterable[TelemetryRecord]) -> dict[str, np.ndarray]:
    """The same columns as ``read_telemetry`` gives, from records in memory."""
    records = list(records)
    return {name: _column_array(name, [format_value(getattr(r, name)) for r in records]) for name in COLUMNS}

