"""The ball's range from the size of its disc in a frame: a measure that no mask threshold sets.

Section III: the 7 cm ball fills 0.59 % of the image at 1 m (the 6.3 cm one 0.48 %), its whole
disc. Eq. 14's alpha_r (0.59 m / sqrt(%)) was measured with the report's mask, which held
(0.59 / 0.768)^2 = 59 % of that disc; a mask cut at a lower share of the peak score (Eq. 11's
alpha) holds more of a ball that the lens and the pixels blur and the light shades, and with the
same alpha_r reads short. The edge of a blurred uniform disc lies at half its peak for any
symmetric blur narrower than the disc, so the pixels at >= half the peak (``DISC_LEVEL``, in
Eq. 11's window about the peak) are the disc. Its equivalent diameter, the pinhole focal length
of Eq. 13's azimuth span and the ball's diameter give the range: a sphere of radius r at range D
subtends 2 asin(r / D).

``range_scale`` holds a run's logged ranges against these: the median of disc range over logged
range over the frames that saw the ball (the 2019 car ran the report's alpha_r with a looser mask,
0.7 of the peak: its logged range reads short).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from controller.params import PerceptionParams
from controller.perception import detect

BALL_DIAMETER_M = {"yellow": 0.07, "green": 0.063}
"""The fiducial spheres by colour (Section III: a 7 cm yellow ball, a 6.3 cm green one)."""
DISC_LEVEL = 0.5
"""The share of the peak score at which a blurred disc's edge lies."""
MIN_FRAMES = 5
"""Fewer frames with both a disc and a logged range than this give no scale (1.0)."""


def focal_px(width_px: int, perception: PerceptionParams) -> float:
    """The pinhole focal length, in pixels, of an image ``width_px`` wide spanning Eq. 13's 100 alpha_x degrees."""
    span_deg = 100.0 * perception.alpha_x_deg_per_pct
    return (width_px / 2.0) / math.tan(math.radians(span_deg / 2.0))


def sphere_range_m(diameter_px: float | np.ndarray, focal_length_px: float,
                   ball_diameter_m: float) -> float | np.ndarray:
    """Range of a sphere whose disc is ``diameter_px`` across: it subtends 2 asin(r / D)."""
    half_angle = np.arctan(np.asarray(diameter_px, float) / (2.0 * focal_length_px))
    return (ball_diameter_m / 2.0) / np.sin(half_angle)


def disc_range_m(frame: np.ndarray, perception: PerceptionParams) -> float:
    """The range of the ball in ``frame`` from its disc at ``DISC_LEVEL`` of the peak; NaN when the
    peak is below p_min (Eq. 10) or the disc touches the frame's edge (cut off, it reads long)."""
    found = detect(frame, dataclasses.replace(perception, alpha_rel=DISC_LEVEL, min_area_pct=0.0), with_mask=True)
    if not found.visible:
        return math.nan
    mask = found.mask
    if mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any():
        return math.nan
    diameter_px = 2.0 * math.sqrt(found.area_px / math.pi)
    return float(sphere_range_m(diameter_px, focal_px(frame.shape[1], perception),
                                BALL_DIAMETER_M[perception.color]))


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
