"""controller/telemetry.py: exact CSV round trips, extra columns, flushing."""

import numpy as np
import pytest

from controller.follower import Follower
from controller.telemetry import (
    COLUMN_DTYPES,
    COLUMNS,
    TelemetryWriter,
    parse_telemetry,
    read_telemetry,
    records_to_columns,
)


def _records(n=20):
    rng = np.random.default_rng(3)
    f = Follower()
    out = []
    for i in range(n):
        frame = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
        frame[20:26, 10 + i:16 + i] = (250, 240, 10)
        out.append(f.step(frame, 0.1 * i).record)
    return out


def test_round_trip_is_exact(tmp_path):
    records = _records()
    path = tmp_path / "t.csv"
    with TelemetryWriter(path, extra_columns=("true_range_m",)) as w:
        for i, r in enumerate(records):
            w.write(r, extra={"true_range_m": 0.1 * i})
    cols = read_telemetry(path)
    assert tuple(cols)[: len(COLUMNS)] == COLUMNS and "true_range_m" in cols
    expected = records_to_columns(records)
    for name in COLUMNS:
        assert cols[name].dtype == expected[name].dtype == COLUMN_DTYPES[name]
        assert np.array_equal(cols[name], expected[name]), name
    assert COLUMN_DTYPES["frame"] == np.int64 and COLUMN_DTYPES["stop_reason"] == np.dtype(object)
    assert np.array_equal(cols["frame"], np.arange(len(records)))
    for name in COLUMNS:  # every value comes back bit for bit
        assert [getattr(r, name) for r in records] == list(cols[name]), name


def test_rows_are_on_disk_before_close(tmp_path):
    path = tmp_path / "t.csv"
    w = TelemetryWriter(path)
    w.write(_records(1)[0])
    assert len(path.read_text().splitlines()) == 2
    w.close()


def test_extra_values_must_match_the_columns(tmp_path):
    with TelemetryWriter(tmp_path / "t.csv", extra_columns=("a",)) as w:
        with pytest.raises(ValueError, match="missing"):
            w.write(_records(1)[0], extra={})
    with pytest.raises(ValueError, match="already a controller column"):
        TelemetryWriter(tmp_path / "u.csv", extra_columns=("duty_left",))


def test_ragged_file_is_refused():
    with pytest.raises(ValueError, match="^telemetry:3: 1 cells"):
        parse_telemetry("a,b\n1,2\n3\n")
    with pytest.raises(ValueError, match="empty"):
        parse_telemetry("")


def test_same_input_same_bytes(tmp_path):
    for name in ("a.csv", "b.csv"):
        with TelemetryWriter(tmp_path / name) as w:
            for r in _records():
                w.write(r)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_a_broken_telemetry_file_is_named_in_the_error(tmp_path):
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("t_s,visible\n0.0,1\n0.1\n")
    with pytest.raises(ValueError, match=r"ragged\.csv:3: 1 cells, header has 2"):
        read_telemetry(ragged)
    latin = tmp_path / "latin.csv"
    latin.write_bytes("t_s,visible\n0.0,\xe9\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin\.csv: not UTF-8 text \(.*\), expected a telemetry CSV"):
        read_telemetry(latin)


def _one_row(tmp_path, edits: dict[str, str]):
    """A telemetry.csv of three real records whose second row (line 3) has ``edits``."""
    path = tmp_path / "telemetry.csv"
    with TelemetryWriter(path, extra_columns=("true_range_m",)) as w:
        for i, r in enumerate(_records(3)):
            w.write(r, extra={"true_range_m": 0.5})
    lines = path.read_text().splitlines()
    header, row = lines[0].split(","), lines[2].split(",")
    for column, cell in edits.items():
        row[header.index(column)] = cell
    lines[2] = ",".join(row)
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("column,cell,reason", [
    ("duty_left", "fast", "'fast' is not a number"),
    ("range_m", "0.5\0\0", "'0.5\\x00\\x00' is not a number"),
    ("true_range_m", "\0", "'\\x00' is not a number"),          # extra columns are numbers too
    ("frame", "1.5", "'1.5' is not a whole number"),
    ("frame", "nan", "'nan' is not a whole number"),
    ("visible", "yes", "'yes' is not a boolean (1/0 or true/false)"),
    ("t_s", "", "'' is not a number"),
])
def test_text_or_nul_in_a_numeric_column_is_refused_with_file_line_and_column(tmp_path, column, cell, reason):
    path = _one_row(tmp_path, {column: cell})
    with pytest.raises(ValueError) as err:
        read_telemetry(path)
    assert str(err.value) == f"{path}:3: column {column!r}: {reason}"


def test_columns_outside_the_record_are_numbers_or_booleans():
    cols = parse_telemetry("time_s,leader_visible,speed\n0.1,True,inf\n0.2,false,nan\n")  # the 2019 car's log
    assert cols["leader_visible"].dtype == bool and list(cols["leader_visible"]) == [True, False]
    assert cols["speed"].dtype == np.float64 and np.isinf(cols["speed"][0]) and np.isnan(cols["speed"][1])
    with pytest.raises(ValueError, match=r"^telemetry:3: column 'leader_visible': '1.5' is not a boolean"):
        parse_telemetry("time_s,leader_visible\n0.1,True\n0.2,1.5\n")


def test_a_cell_longer_than_the_csv_limit_is_refused_in_one_line(tmp_path):
    path = _one_row(tmp_path, {"duty_left": "9" * 200_000})
    with pytest.raises(ValueError, match=rf"^{path}:3: field larger than field limit"):
        read_telemetry(path)
