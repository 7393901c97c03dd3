"""The sheet's speed fitted to a run's frames at the edges of its blind spans (``twin reenact --sheet-speed auto``).

On the frames next to a span's start and end the recorded sheet hides part of the ball: its mask shrinks (Eq. 12)
and the range read from it (Eq. 14) jumps. The twin's sheet slides across the line of sight at
``Scenario.sheet_speed_mps`` (``twin.scenario.scenario_types.Scenario.sheet_edge_m``); the speed kept is the one
whose closed-loop runs give the mask areas nearest the recorded ones on those frames, all spans at once. A
blind span whose frames kept a sub-threshold mask was the far ball, not the sheet (``too_small_spans``): it is
left out of the fit, and the re-enactment keeps the instant stand-in there (``reenact.ReenactedScenario``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence, Union

import numpy as np

from twin.scenario.scenario_types import check_sheet_speed_mps

EDGE_FRAMES = 2
"""Frames compared on each side of each end of a span: the last ones before it, its first and last ones, the
first ones after it (a partial cover lasts a frame or two at the 2019 car's 10 Hz)."""
SPEED_GRID_MPS = tuple(float(v) for v in 0.1 * 2.0 ** (np.arange(16) / 3.0))
"""The speeds tried first, 0.1 to 3.2 m/s a factor 2^(1/3) apart: an edge crosses the 2019 ball's silhouette
(about 5 cm wide in the sheet's plane) in 0.5 s to 0.016 s, about 5 frames to a fifth of one."""
REFINE_POINTS = 7
"""Speeds tried between the best one's two neighbours on the grid, after it: 3 % apart."""

SheetSpeed = Union[str, float]
"""``auto`` (fitted to a recorded run's frames; a twin-made run's own), ``instant``, or m/s
(``calibration.runs.reenact.with_sheet_speed``)."""


def check_sheet_speed(choice: object) -> SheetSpeed:
    """``choice`` as a ``SheetSpeed`` (a number's text too); else a one-line ValueError. Light: ``twin``'s
    argument parser calls it before MuJoCo loads."""
    if choice in ("auto", "instant"):
        return str(choice)
    value = choice
    if isinstance(choice, str):
        try:
            value = float(choice)
        except ValueError:
            pass
    return check_sheet_speed_mps(value, "sheet speed (auto, instant or m/s)")


@dataclass(frozen=True)
class SheetFit:
    """The fitted speed and how well each speed tried matched."""

    speed_mps: float
    score_px2: float
    """Mean squared difference of the mask areas (px^2) on ``frames``, twin against recorded, at ``speed_mps``."""
    instant_score_px2: float
    """The same with the instant sheet (``sheet_speed_mps`` None)."""
    frames: tuple[int, ...]
    tied_mps: tuple[float, float]
    """The slowest and fastest speeds tried that score as well as ``speed_mps``: the fit's resolution."""
    tried: tuple[tuple[float, float], ...]
    """(speed m/s, score px^2) of every speed tried, by speed."""

    def summary(self) -> dict:
        """The fit's numbers for ``reenact.json``."""
        return {"sheet_speed_mps": self.speed_mps, "sheet_fit_score_px2": self.score_px2,
                "sheet_fit_instant_score_px2": self.instant_score_px2, "sheet_fit_frames": list(self.frames),
                "sheet_fit_tied_mps": list(self.tied_mps)}


def edge_frames(t_s: np.ndarray, spans: Sequence[tuple[float, float]], per_side: int = EDGE_FRAMES) -> np.ndarray:
    """The indices of the frames next to each span's ends: ``per_side`` before it, its first and last
    ``per_side``, and ``per_side`` after it; sorted, each once."""
    t_s = np.asarray(t_s, float)
    chosen: set[int] = set()
    for start, end in spans:
        before, inside, after = (np.flatnonzero(t_s < start), np.flatnonzero((t_s >= start) & (t_s < end)),
                                 np.flatnonzero(t_s >= end))
        chosen.update(before[-per_side:].tolist(), inside[:per_side].tolist(), inside[-per_side:].tolist(),
                      after[:per_side].tolist())
    return np.array(sorted(chosen), int)


def mask_px(masks: Sequence[np.ndarray]) -> np.ndarray:
    """The pixels of each frame's target mask (``frames.npz``'s ``mask``, the car's own), seen or not."""
    return np.array([int(np.count_nonzero(m)) for m in masks], int)


def too_small_spans(t_s: np.ndarray, spans: Sequence[tuple[float, float]],
                    frame_mask_px: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The blind spans whose every frame kept part of the ball's mask (> 0 px, so under Eq. 12's minimum size):
    the ball too small for the car (far), not hidden; a sheet over the ball leaves an empty mask.

    ``frame_mask_px``: each frame's mask pixels (``mask_px``); a frame is in a span from its start on, before its
    end."""
    t_s, frame_mask_px = np.asarray(t_s, float), np.asarray(frame_mask_px, int)
    small = []
    for start, end in spans:
        inside = frame_mask_px[(t_s >= start) & (t_s < end)]
        if len(inside) and np.all(inside > 0):
            small.append((start, end))
    return tuple(small)


def seen_area_px(visible: np.ndarray, area_px: np.ndarray) -> np.ndarray:
    """The mask area the controller used on each frame: 0 where it saw no ball (Eq. 12's threshold)."""
    return np.where(np.asarray(visible, bool), np.asarray(area_px, float), 0.0)


def edge_score_px2(real_area_px: np.ndarray, twin_area_px: np.ndarray, frames: np.ndarray) -> float:
    """Mean squared difference of the two runs' mask areas on ``frames``, px^2."""
    return float(np.mean((np.asarray(twin_area_px, float)[frames] - np.asarray(real_area_px, float)[frames]) ** 2))


def fit_sheet_speed(twin_area_px: Callable[[float | None], np.ndarray], real_area_px: np.ndarray,
                    frames: np.ndarray, grid_mps: Sequence[float] = SPEED_GRID_MPS,
                    refine_points: int = REFINE_POINTS) -> SheetFit:
    """The speed in ``grid_mps`` (then refined between the best one's neighbours) whose run,
    ``twin_area_px(speed)`` (the seen area per frame, None: the instant sheet), matches ``real_area_px``
    best on ``frames``; of equal scores, the one nearest the middle of the tied speeds."""
    if len(frames) == 0:
        raise ValueError("sheet speed: no frames next to a sheet span to fit it on")
    grid = sorted(float(v) for v in grid_mps)
    scores: dict[float, float] = {}

    def score(speed: float) -> float:
        if speed not in scores:
            scores[speed] = edge_score_px2(real_area_px, twin_area_px(speed), frames)
        return scores[speed]

    best = min(grid, key=lambda v: (score(v), v))
    i = grid.index(best)
    low, high = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    for v in np.geomspace(low, high, refine_points + 2)[1:-1]:  # between them, the ends tried already
        score(float(v))
    best_score = min(scores.values())
    tied = sorted(v for v, s in scores.items() if s == best_score)
    middle = float(np.sqrt(tied[0] * tied[-1]))
    speed = min(tied, key=lambda v: abs(np.log(v / middle)))
    return SheetFit(speed, best_score, edge_score_px2(real_area_px, twin_area_px(None), frames),
                    tuple(int(f) for f in frames), (tied[0], tied[-1]), tuple(sorted(scores.items())))
