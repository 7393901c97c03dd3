"""The numbers that say how a run went, from its telemetry columns."""
from __future__ import annotations

from typing import Mapping

import numpy as np

LOST_WINDOW_S = 1.0
"""``lost_at_end``: the ball was not seen in the last this-many seconds."""


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def blind_runs(visible: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) frame index of each run of frames without the ball."""
    runs, first = [], None
    for i, seen in enumerate(visible):
        if not seen and first is None:
            first = i
        elif seen and first is not None:
            runs.append((first, i - 1))
            first = None
    if first is not None:
        runs.append((first, len(visible) - 1))
    return runs


def blind_spans(t_s: np.ndarray, visible: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) of each run of frames without the ball: from its first frame to the next frame
    that sees it (to the last frame for a run still open at the end)."""
    n = len(t_s)
    return [(float(t_s[first]), float(t_s[min(last + 1, n - 1)])) for first, last in blind_runs(visible)]


def longest_blind_s(t_s: np.ndarray, visible: np.ndarray) -> float:
    """Longest time without the ball: from a frame that misses it to the next that sees it (or the end)."""
    return max((end - start for start, end in blind_spans(t_s, visible)), default=0.0)


def summarize(cols: Mapping[str, np.ndarray], desired_range_m: float) -> dict[str, float | bool]:
    """Range and angle keeping against r_d and 0 deg (true values), visibility, filter error."""
    t, visible = cols["t_s"], cols["visible"].astype(bool)
    true_range, true_angle = cols["true_range_m"], cols["true_angle_deg"]
    return {
        "mean_range_m": float(np.mean(true_range)),
        "rms_range_error_m": _rms(true_range - desired_range_m),
        "rms_angle_deg": _rms(true_angle),
        "visible_fraction": float(np.mean(visible)),
        "longest_blind_s": longest_blind_s(t, visible),
        "lost_at_end": bool(not visible[t >= t[-1] - LOST_WINDOW_S].any()),
        "kf_rms_range_error_m": _rms(cols["kf_range_m"] - true_range),
        "kf_rms_angle_error_deg": _rms(cols["kf_angle_deg"] - true_angle),
        "mean_measured_range_m": float(np.mean(cols["range_m"][visible])) if visible.any() else float("nan"),
    }
