"""Two logs of the same run, frame by frame: a recorded run against its re-enactment in the twin.

Both logs are in this project's telemetry columns (``controller.runlog.load_run`` maps the
2019 car's log onto them) and have one row per frame at the same capture times, as a
re-enactment captures its frames at the recorded ones. ``compare_logs`` gives the per-frame
table of ``compare.csv`` and the summary numbers: visibility agreement, the blind spans of
each log, RMS differences of the raw range (Eq. 14), the raw angle (Eq. 13) and the duties
(Eq. 21) over the frames where both see the ball, and the final range.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from controller.telemetry import format_value
from twin.run_summary import blind_spans

COMPARED = ("visible", "range_m", "angle_deg", "duty_left", "duty_right")
"""The columns compared, each written as ``real_X`` and ``twin_X`` in ``compare.csv``."""


@dataclass(frozen=True)
class Comparison:
    """A recorded log against the twin's, frame by frame."""

    table: dict[str, np.ndarray]
    """``t_s`` and ``real_X``/``twin_X`` for each of ``COMPARED``."""
    real_blind: list[tuple[float, float]]
    """(start, end) of each span without the ball (``twin.run_summary.blind_spans``)."""
    twin_blind: list[tuple[float, float]]

    @property
    def both_visible(self) -> np.ndarray:
        return self.table["real_visible"] & self.table["twin_visible"]

    @property
    def visibility_agreement(self) -> float:
        """The share of frames on which both logs agree whether the ball is seen."""
        return float(np.mean(self.table["real_visible"] == self.table["twin_visible"]))

    def rms(self, column: str) -> float:
        """RMS of twin - real over the frames both see (nan when there are none)."""
        both = self.both_visible
        if not both.any():
            return float("nan")
        diff = self.table[f"twin_{column}"][both] - self.table[f"real_{column}"][both]
        return float(np.sqrt(np.mean(diff ** 2)))

    def final_range_m(self, which: str) -> float:
        """The raw range of the last frame that ``which`` (``real`` or ``twin``) saw the ball in (nan: never)."""
        seen = np.flatnonzero(self.table[f"{which}_visible"])
        return float(self.table[f"{which}_range_m"][seen[-1]]) if len(seen) else float("nan")

    def summary(self) -> dict[str, float | int | list]:
        """The numbers a re-enactment reports."""
        return {
            "frames": int(len(self.table["t_s"])),
            "both_visible_frames": int(self.both_visible.sum()),
            "visibility_agreement": self.visibility_agreement,
            "real_blind_spans": [[start, end - start] for start, end in self.real_blind],
            "twin_blind_spans": [[start, end - start] for start, end in self.twin_blind],
            "rms_range_m": self.rms("range_m"),
            "rms_angle_deg": self.rms("angle_deg"),
            "rms_duty_left": self.rms("duty_left"),
            "rms_duty_right": self.rms("duty_right"),
            "real_final_range_m": self.final_range_m("real"),
            "twin_final_range_m": self.final_range_m("twin"),
        }

    def write_csv(self, path: str | Path) -> None:
        """``compare.csv``: one row per frame, floats as ``repr``, booleans as 1/0."""
        names = list(self.table)
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(names)
            for row in zip(*(self.table[n] for n in names)):
                writer.writerow([format_value(v) for v in row])


def compare_logs(real: Mapping[str, np.ndarray], twin: Mapping[str, np.ndarray],
                 time_tolerance_s: float = 1e-3) -> Comparison:
    """Frame by frame; the logs must have the same frames at the same times (within ``time_tolerance_s``)."""
    n_real, n_twin = len(real["t_s"]), len(twin["t_s"])
    if n_real != n_twin:
        raise ValueError(f"the logs have {n_real} and {n_twin} frames; a re-enactment has one per recorded frame")
    t_real, t_twin = np.asarray(real["t_s"], float), np.asarray(twin["t_s"], float)
    worst = float(np.max(np.abs(t_real - t_twin))) if n_real else 0.0
    if worst > time_tolerance_s:
        raise ValueError(f"frame times differ by up to {worst:.4f} s; compare logs captured at the same times")
    table: dict[str, np.ndarray] = {"t_s": t_real}
    for name in COMPARED:
        for which, log in (("real", real), ("twin", twin)):
            values = np.asarray(log[name])
            table[f"{which}_{name}"] = values.astype(bool) if name == "visible" else values.astype(float)
    return Comparison(table, blind_spans(t_real, table["real_visible"]), blind_spans(t_twin, table["twin_visible"]))
