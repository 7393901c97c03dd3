"""The ball's range from the size of its disc in a frame: a measure that no mask threshold sets.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/runs/ball_disc.py".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import cv2
import numpy as np

from calibration.runs.odometry import CameraGeometry
from controller.params import PerceptionParams
from controller.perception import check_frame, score_map

BALL_DIAMETER_M = {"yellow": 0.07, "green": 0.063}
"""The fiducial spheres by colour (Section III: a 7 cm yellow ball, a 6.3 cm green one; the model's
``truck.xml`` spheres are tested against the same numbers)."""
DISC_LEVEL = 0.5
"""Where a blurred disc's edge lies, between its background's score (0) and its peak's (1)."""
BACKGROUND_RING_PX = (2.0, 4.0)
"""The ring about the disc, this far outside its equivalent radius, whose median score is its background."""
MIN_FRAMES = 5
"""Fewer frames with both a disc and a logged range than this give no scale (1.0)."""


def sphere_range_m(diameter_px: float | np.ndarray, focal_length_px: float,
                   ball_diameter_m: float) -> float | np.ndarray:
    """Range of a sphere whose disc is ``diameter_px`` across on the optical axis: it subtends 2 asin(r / D)."""
    half_angle = np.arctan(np.asarray(diameter_px, float) / (2.0 * focal_length_px))
    return (ball_diameter_m / 2.0) / np.sin(half_angle)


def _component(mask: np.ndarray, row: int, col: int) -> np.ndarray:
    """The 8-connected part of ``mask`` that holds pixel (row, col)."""
    _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    return labels == labels[row, col]


def disc_range_m(frame: np.ndarray, perception: PerceptionParams) -> float:
    """The range of the ball in ``frame`` from its disc; NaN when the peak is below p_min (Eq. 10) or the
    disc touches the frame's edge (cut off, it would read long).

    The disc is the 8-connected region about the peak whose score is at least ``DISC_LEVEL`` of the way
    from its background (the median score of ``BACKGROUND_RING_PX`` about a first disc, at half the peak) to the
    peak. Off the optical axis by phi a sphere's image grows by 1 / cos^3 phi, which its equivalent
    diameter takes back; the focal length and the axis are those of Eq. 13's azimuth span
    (``calibration.runs.odometry.CameraGeometry``).
    """
    check_frame(frame)
    height, width = frame.shape[:2]
    score, scale = score_map(frame, perception.color)
    score = score.astype(np.float32)
    row, col = divmod(int(np.argmax(score)), width)
    peak = float(score[row, col])
    if peak / scale < perception.p_min:
        return math.nan
    disc = _component(score >= DISC_LEVEL * peak, row, col)
    rows, cols = np.indices(score.shape)
    distance = np.hypot(rows - rows[disc].mean(), cols - cols[disc].mean())
    radius = math.sqrt(disc.sum() / math.pi)
    ring = (distance >= radius + BACKGROUND_RING_PX[0]) & (distance <= radius + BACKGROUND_RING_PX[1]) & ~disc
    background = float(np.median(score[ring])) if ring.any() else 0.0
    disc = _component(score >= background + DISC_LEVEL * (peak - background), row, col)
    if disc[0].any() or disc[-1].any() or disc[:, 0].any() or disc[:, -1].any():
        return math.nan
    camera = CameraGeometry.from_perception(perception, width, height)
    off_x = cols[disc].mean() + 0.5 - camera.centre_x_px
    off_y = rows[disc].mean() + 0.5 - height / 2.0
    cos_off = math.cos(math.atan(math.hypot(off_x, off_y) / camera.focal_px))
    diameter_px = 2.0 * math.sqrt(disc.sum() / math.pi) * cos_off ** 1.5
    return float(sphere_range_m(diameter_px, camera.focal_px, BALL_DIAMETER_M[perception.color]))


@dataclass(frozen=True)
class RangeScale:
    """How far the ball was, over how far the log says: ``scale`` x logged range = the disc's range."""

    scale: float
    frames: int
    """The frames it is the median of (0 when it is not measured)."""
    source: str
    """``frames`` (measured on the run's frames), ``given``, ``few frames`` (fewer than ``MIN_FRAMES`` with a
    disc and a logged range) or ``no frames`` (a run folder without them); the last two leave the log as it is."""


def range_scale(frames: Iterable[np.ndarray], logged_range_m: np.ndarray, perception: PerceptionParams) -> RangeScale:
    """The median of disc range over logged range on the (H, W, 3) ``frames`` (one per logged range, read
    in turn) whose logged range is > 0."""
    logged = np.asarray(logged_range_m, float)
    ratios = [disc_range_m(frame, perception) / r for frame, r in zip(frames, logged) if np.isfinite(r) and r > 0]
    ratios = [q for q in ratios if np.isfinite(q)]
    if len(ratios) < MIN_FRAMES:
        return RangeScale(1.0, len(ratios), "few frames")
    return RangeScale(float(np.median(ratios)), len(ratios), "frames")
