"""The benchmarks' tables (``make bench``): one row format, a Markdown table that lines up in a terminal.

Four columns: what is measured, its value, what it is compared with (the previous way, a floor, the
report), and the goal. ``publish`` prints a bench's tables and writes them to ``out/bench/NAME.md``.
"""
from __future__ import annotations

from pathlib import Path

WIDTHS = (46, 13, 30, 24)
"""Characters of the label, value, reference and target columns."""
BENCH_DIR = Path(__file__).resolve().parents[1] / "out" / "bench"
"""Where ``make bench`` leaves the tables, one Markdown file per bench, for the docs to include."""


def publish(name: str, text: str, out_dir: Path = BENCH_DIR) -> Path:
    """Print a bench's ``text`` and write it to ``out_dir/NAME.md``; returns the file's path."""
    print(text)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{name}.md"
    path.write_text(text + "\n", encoding="utf-8")
    return path


def table_row(label: str, value: str, reference: str, target: str) -> str:
    """One row: the label and the reference left-aligned, the value right-aligned."""
    label_w, value_w, reference_w, target_w = WIDTHS
    return f"| {label:<{label_w}} | {value:>{value_w}} | {reference:<{reference_w}} | {target:<{target_w}} |"


def table_head(title: str, reference: str) -> list[str]:
    """The header row (``title``, value, ``reference``, target) and the rule under it."""
    return [table_row(title, "value", reference, "target"), table_row(*("-" * width for width in WIDTHS))]
