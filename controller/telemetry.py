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

from controller.tomlfile import read_text_file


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
    """Why the step commanded a stop: "" (the law steered), ``coast_limit``, ``no_ball``, ``not_finite``,
    ``controller_error`` (``controller.safety_layer``), or a controller's own reason."""


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(TelemetryRecord))
"""The controller's columns, in file order."""
MAX_TELEMETRY_BYTES = 128 << 20
"""A telemetry.csv is at most 128 MiB (an hour at 15 Hz is about 25 MB); a larger one is refused unread."""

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


def _text(cell: str) -> str:
    if "\0" in cell:
        raise ValueError("NUL byte in text")
    return cell


def _flag(cell: str) -> bool:
    flag = _BOOL_WORDS.get(cell.strip().lower())
    if flag is None:
        raise ValueError(f"{cell[:40]!r} is not a boolean (1/0 or true/false)")
    return flag


def _number(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        raise ValueError(f"{cell[:40]!r} is not a number") from None


def _whole(cell: str) -> int:
    value = _number(cell)
    if not (value.is_integer() and abs(value) <= 2**53):
        raise ValueError(f"{cell[:40]!r} is not a whole number")
    return int(value)


_PARSERS = {"str": (_text, object), "bool": (_flag, bool), "int": (_whole, np.int64), "float": (_number, np.float64)}
"""Column kind -> (cell parser raising ``ValueError`` with the reason, array dtype)."""


def _kind(name: str, first_cell: str) -> str:
    """The record's type of a column; outside the record, bool if its first cell is true/false, else float."""
    kind = _KINDS.get(name)
    if kind is None:
        return "bool" if first_cell.strip().lower() in ("true", "false") else "float"
    return kind if kind in _PARSERS else "float"


COLUMN_DTYPES: dict[str, np.dtype] = {name: np.dtype(_PARSERS[_kind(name, "")][1]) for name in COLUMNS}
"""The array dtype of each controller column, as ``read_telemetry`` gives it (bool, int64, float64, object)."""


def _parse(lines: Iterable[str], source: str) -> dict[str, np.ndarray]:
    """Columns of CSV lines, converted cell by cell as they are read (no copy of the text is kept)."""
    reader = csv.reader(lines)
    try:
        return _parse_rows(reader, source)
    except csv.Error as err:  # a cell longer than csv.field_size_limit(), a stray quote
        raise ValueError(f"{source}:{reader.line_num}: {err}") from None


def _parse_rows(reader: Any, source: str) -> dict[str, np.ndarray]:
    header = next(reader, None)
    if header is None:
        raise ValueError(f"{source}: empty telemetry file: no header")
    kinds: Optional[list[str]] = None
    values: list[list[Any]] = [[] for _ in header]
    for row in reader:
        if len(row) != len(header):
            raise ValueError(f"{source}:{reader.line_num}: {len(row)} cells, header has {len(header)}")
        if kinds is None:
            kinds = [_kind(name, cell) for name, cell in zip(header, row)]
        for j, cell in enumerate(row):
            try:
                values[j].append(_PARSERS[kinds[j]][0](cell))
            except ValueError as err:
                raise ValueError(f"{source}:{reader.line_num}: column {header[j]!r}: {err}") from None
    kinds = kinds or [_kind(name, "") for name in header]
    return {name: np.array(column, dtype=_PARSERS[kind][1]) for name, kind, column in zip(header, kinds, values)}


def read_telemetry(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a telemetry CSV as arrays (bool, int64, float64, or object for ``TEXT_COLUMNS``).

    A file that is not a regular one (a FIFO, a folder), larger than ``MAX_TELEMETRY_BYTES``, not UTF-8,
    empty, ragged, or with a cell that does not fit its column raises ``ValueError`` ``path:line: ...``.
    """
    text = read_text_file(Path(path), "telemetry", MAX_TELEMETRY_BYTES, expected="a telemetry CSV")
    return parse_telemetry(text, str(path))


def parse_telemetry(text: str, source: str = "telemetry") -> dict[str, np.ndarray]:
    """Columns of telemetry CSV text, checked as ``read_telemetry`` checks a file (``source`` names it)."""
    return _parse(io.StringIO(text, newline=""), source)


def records_to_columns(records: Iterable[TelemetryRecord]) -> dict[str, np.ndarray]:
    """The same columns as ``read_telemetry`` gives, from records in memory."""
    records = list(records)
    columns = {}
    for name in COLUMNS:
        parse, dtype = _PARSERS[_kind(name, "")]
        columns[name] = np.array([parse(format_value(getattr(r, name))) for r in records], dtype=dtype)
    return columns

