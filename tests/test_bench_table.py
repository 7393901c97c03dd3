"""benchmarks/table.py: the one row format of the benchmarks' tables (twin, sweep, calibration and fidelity benches)."""
from benchmarks.table import WIDTHS, table_head, table_row


def test_rows_line_up_under_the_head_and_long_cells_are_kept_whole():
    head = table_head("twin", "previous / floor")
    row = table_row("render + exposure, 80x60", "0.41 ms", "", "")
    assert head[0].split("|")[1:-1] == [" twin".ljust(WIDTHS[0] + 2), " value".rjust(WIDTHS[1] + 1) + " ",
                                        " previous / floor".ljust(WIDTHS[2] + 2), " target".ljust(WIDTHS[3] + 2)]
    assert set(head[1].replace("|", "").replace(" ", "")) == {"-"}
    assert len(head[0]) == len(head[1]) == len(row) == sum(WIDTHS) + 3 * len(WIDTHS) + 1
    assert [i for i, c in enumerate(row) if c == "|"] == [i for i, c in enumerate(head[1]) if c == "|"]
    long = table_row("x" * 60, "1", "", "")
    assert "x" * 60 in long and long.endswith("|")


def test_the_benches_share_it():
    import inspect

    import benchmarks.calibration
    import benchmarks.fidelity
    import benchmarks.sweep
    import benchmarks.twin

    for bench in (benchmarks.twin, benchmarks.sweep, benchmarks.calibration, benchmarks.fidelity):
        assert bench.table_row is table_row and "_row(" not in inspect.getsource(bench).replace("table_row(", "")
