"""The overhead camera's pitch from hand-labelled floorboard seams: lines parallel on the floor meet at one image point.

A floor direction (dx, dy, 0) seen by :class:`calibration.overhead.tracks.FloorCamera` (no roll) vanishes at
row ``cy - f tan(pitch)`` whatever its yaw, so the seams' common point gives the pitch from the focal length and
the principal row alone: no ball, no known size. Each seam is a pair of pixel points along it (``[[seam]]``).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import least_squares

SEAM_MIN_PX = 20.0
"""A seam's labelled ends at least this far apart: at 1 px per end, shorter seams point nowhere in particular."""
PARALLEL_CONDITION_MAX = 1e6
"""Above this condition number the seams' lines do not cross in the image (parallel there: a camera looking
straight down, or a single seam labelled several times)."""


@dataclasses.dataclass(frozen=True)
class SeamPitch:
    """The seams' vanishing point and the pitch it gives."""

    pitch_deg: float
    pitch_sigma_deg: float
    """Standard error from the seams' own scatter about the common point (labels' pixel errors)."""
    vanishing_px: tuple[float, float]
    residual_px: tuple[float, ...]
    """Each seam's RMS end distance from the line through the vanishing point and its midpoint."""


MIN_SEAMS = 3
"""Seams a pitch is read from: two lines always meet, so the error of their point needs a third."""


def seams_array(seams_px: object) -> np.ndarray:
    """``seams_px`` as an (N, 2, 2) array (seam, end, u/v), N >= MIN_SEAMS, each seam's ends SEAM_MIN_PX or more
    apart."""
    try:
        seams = np.asarray(seams_px, float)
    except (TypeError, ValueError):
        seams = np.zeros(0)
    if seams.ndim != 3 or seams.shape[1:] != (2, 2) or not np.all(np.isfinite(seams)):
        raise ValueError("seams: expected a list of seams, each two [u, v] pixel points along it")
    if len(seams) < MIN_SEAMS:
        raise ValueError(f"seams: {len(seams)} seam(s), expected at least {MIN_SEAMS}: two always meet at a point, "
                         "so a third gives the scatter the pitch's error comes from")
    lengths = np.hypot(*(seams[:, 1] - seams[:, 0]).T)
    if lengths.min() < SEAM_MIN_PX:
        k = int(np.argmin(lengths))
        raise ValueError(f"seam {k + 1}: its ends are {lengths[k]:.1f} px apart, expected at least {SEAM_MIN_PX:g}")
    return seams


def _end_residuals_px(point: np.ndarray, seams: np.ndarray) -> np.ndarray:
    """Distances of each seam's two ends from the line through ``point`` and the seam's midpoint."""
    mid = seams.mean(axis=1)
    direction = point - mid
    normal = np.column_stack([-direction[:, 1], direction[:, 0]]) / np.linalg.norm(direction, axis=1)[:, None]
    return np.einsum("nj,nkj->nk", normal, seams - mid[:, None, :]).ravel()


def vanishing_point_px(seams_px: object) -> tuple[np.ndarray, np.ndarray]:
    """The point (u, v) nearest all seams' lines and its 2x2 covariance (px^2) from their scatter.

    Start: the least-squares crossing of the lines; then the point whose lines through each seam's midpoint pass
    nearest its labelled ends (the error is the ends' pixels, not the lines' distance far from the seams).
    """
    seams = seams_array(seams_px)
    along = seams[:, 1] - seams[:, 0]
    normal = np.column_stack([along[:, 1], -along[:, 0]]) / np.hypot(*along.T)[:, None]
    offset = np.sum(normal * seams[:, 0], axis=1)
    normal_matrix = normal.T @ normal
    if np.linalg.cond(normal_matrix) > PARALLEL_CONDITION_MAX:
        raise ValueError("seams: their lines are parallel in the image and meet at no point")
    start = np.linalg.solve(normal_matrix, normal.T @ offset)
    fit = least_squares(_end_residuals_px, start, args=(seams,))
    dof = max(fit.fun.size - 2, 1)
    covariance = np.linalg.pinv(fit.jac.T @ fit.jac) * float(fit.fun @ fit.fun) / dof
    return fit.x, covariance


def pitch_from_seams(seams_px: object, focal_px: float, cy_px: float) -> SeamPitch:
    """The camera's pitch (deg down from level) from floor seams, the focal length and the principal row ``cy_px``:
    atan((cy - v_vanishing) / f), the standard error through the vanishing row's."""
    point, covariance = vanishing_point_px(seams_px)
    rise = (cy_px - point[1]) / focal_px
    pitch_deg = math.degrees(math.atan(rise))
    if not 0.0 < pitch_deg < 90.0:
        raise ValueError(f"seams: they meet at row {point[1]:.0f} px, not above the centre row {cy_px:g}: "
                         f"not floor lines seen from above")
    sigma_deg = math.degrees(math.sqrt(max(covariance[1, 1], 0.0)) / focal_px / (1.0 + rise ** 2))
    residual = _end_residuals_px(point, seams_array(seams_px)).reshape(-1, 2)
    return SeamPitch(pitch_deg, sigma_deg, (float(point[0]), float(point[1])),
                     tuple(float(r) for r in np.sqrt(np.mean(residual ** 2, axis=1))))
