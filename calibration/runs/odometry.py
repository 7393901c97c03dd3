"""Visual odometry: the follower's yaw rate from its own onboard frames.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/runs/odometry.py".

>>> track = estimate_yaw(frames, t_s)              # doctest: +SKIP
>>> track.yaw_rate_dps, track.pair_ncc              # doctest: +SKIP
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from controller.frame_size import FRAME_HEIGHT_PX, FRAME_WIDTH_PX
from controller.params import PerceptionParams


@dataclass(frozen=True)
class CameraGeometry:
    """The pinhole whose image spans Eq. 13's azimuths, and its cylindrical resampling."""

    width_px: int
    height_px: int
    focal_px: float
    centre_x_px: float
    """Column of the optical axis, from the image's left edge."""

    @classmethod
    def from_perception(cls, perception: PerceptionParams, width_px: int = FRAME_WIDTH_PX,
                        height_px: int = FRAME_HEIGHT_PX) -> "CameraGeometry":
        """Eq. 13: the left edge at ``beta0_deg``, the right edge ``100 alpha_x_deg_per_pct`` further."""
        left = math.radians(perception.beta0_deg)
        right = math.radians(perception.beta0_deg + 100.0 * perception.alpha_x_deg_per_pct)
        focal_px = width_px / (math.tan(right) - math.tan(left))
        return cls(width_px, height_px, focal_px, -focal_px * math.tan(left))

    @property
    def azimuth_span_rad(self) -> tuple[float, float]:
        """Azimuth of the image's left and right edges (counter-clockwise negative: to the left)."""
        return (math.atan(-self.centre_x_px / self.focal_px),
                math.atan((self.width_px - self.centre_x_px) / self.focal_px))

    @property
    def deg_per_column(self) -> float:
        """Azimuth step of one column of the cylindrical image."""
        left, right = self.azimuth_span_rad
        return math.degrees(right - left) / self.width_px

    def cylinder_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``cv2.remap`` maps from the cylinder (equal azimuth steps, rows valid at every column) to the frame."""
        left, right = self.azimuth_span_rad
        step = (right - left) / self.width_px
        azimuth = left + step * (np.arange(self.width_px) + 0.5)
        centre_y = (self.height_px - 1) / 2.0
        half_rows = centre_y * math.cos(max(abs(left), abs(right)))  # every row inside the frame
        heights = np.linspace(-half_rows, half_rows, int(2 * half_rows) + 1)
        map_x = np.broadcast_to(self.centre_x_px + self.focal_px * np.tan(azimuth) - 0.5, (len(heights), self.width_px))
        map_y = centre_y + heights[:, None] / np.cos(azimuth)[None, :]
        return map_x.astype(np.float32), map_y.astype(np.float32)


@dataclass(frozen=True)
class OdometryConfig:
    """How pairs are matched and the yaw rate is formed."""

    baselines: int = 2
    """Each frame is matched with this many previous ones (1: consecutive only)."""
    min_overlap_frac: float = 0.3
    """A shift must leave this share of the columns in both frames (0.3: up to 56 of 80 columns, 35 deg)."""
    max_yaw_rate_dps: float = 200.0
    """No pair is matched at a shift that needs a faster turn over its logged interval (the car spins
    at 130-134 deg/s, Section III): a blank wall matches well at wrong shifts, mostly the largest."""
    min_search_deg: float = 5.0
    """Shifts up to this are always searched (logged intervals can be shorter than the real ones)."""
    max_pitch_px: int = 2
    """Rows of vertical shift searched (the car bobs)."""
    min_ncc: float = 0.7
    """Pairs that match worse than this are left out, unless a triangle vouches for them (``min_weak_ncc``)."""
    min_weak_ncc: float = 0.45
    """A pair matching at least this well (and below ``min_ncc``) is kept when it closes a triangle of frames
    (each pair of the three at least this good) within ``outlier_deg``. In a pivot the 2019 frames' matches
    across a pair of frames (shifts of 7-10 deg, the truck moving in front) score 0.45-0.7: left out, the
    odometry broke into two-frame segments whose rate was a pair's small shift over a logged interval
    (12-19 deg/s where the car turned at 45-60). A wrong match (a shift beyond the overlap, a bare wall)
    rarely closes a triangle."""
    huber_deg: float = 0.6
    """Residual beyond which a pair's weight falls (about one column)."""
    outlier_deg: float = 2.0
    """Residual beyond which a pair counts as inconsistent with the others."""
    window_frames: int = 4
    """Frame intervals the yaw rate is taken over, centred on the frame (even: the 2019 car's frames come in pairs)."""
    min_texture: float = 8.0
    """Shared columns whose horizontal gradient has a lower RMS (Sobel units, grey levels) hold nothing to
    match: a blank wall with the sensor's noise gives about 3.3."""
    blur_px: float = 0.8
    """Gaussian blur before the gradients (the real frames are block means of a dithered video)."""

    def __post_init__(self) -> None:
        if self.baselines < 1:
            raise ValueError(f"baselines: must be >= 1, got {self.baselines!r}")
        if not 0.05 <= self.min_overlap_frac < 1.0:
            raise ValueError(f"min_overlap_frac: must be in [0.05, 1), got {self.min_overlap_frac!r}")
        if not 0.0 <= self.min_weak_ncc <= self.min_ncc:
            raise ValueError(f"min_weak_ncc: must be in [0, min_ncc], got {self.min_weak_ncc!r}")
        if self.window_frames < 2 or self.window_frames % 2:
            raise ValueError(f"window_frames: must be even and >= 2, got {self.window_frames!r}")


@dataclass(frozen=True)
class PairMatch:
    """Frames ``first`` and ``second``: the yaw between them and how well they match."""

    first: int
    second: int
    yaw_deg: float
    """Counter-clockwise positive: the scene moved right in the image."""
    ncc: float
    pitch_px: int


@dataclass
class YawTrack:
    """The odometry of a run, one entry per frame (entry i of the pair arrays: frames i-1 and i)."""

    t_s: np.ndarray
    yaw_deg: np.ndarray
    """Heading from the frames, relative to the first frame of its segment; NaN where no pair reaches it."""
    segment: np.ndarray
    """Frames joined by confident pairs share a segment number (-1: a frame no pair reaches)."""
    yaw_rate_dps: np.ndarray
    """Yaw rate over ``window_frames`` intervals around the frame, counter-clockwise positive; NaN where unknown."""
    rate_from: np.ndarray
    """First frame of the rate's window (-1 where unknown)."""
    rate_to: np.ndarray
    """Last frame of the rate's window (fewer than ``window_frames`` intervals at a segment's ends)."""
    pair_yaw_deg: np.ndarray
    """Yaw from frame i-1 to frame i as solved from all pairs (NaN for i = 0 or across segments)."""
    pair_ncc: np.ndarray
    """Confidence of the direct match of frames i-1 and i: its NCC, -1 to 1 (NaN for i = 0)."""
    pair_consistent: np.ndarray
    """The direct match agrees with the solved yaw within ``outlier_deg`` (and was confident)."""
    matches: list[PairMatch]


# ---------------------------------------------------------------- one pair

def gradient_image(frame: np.ndarray, maps: tuple[np.ndarray, np.ndarray], blur_px: float) -> np.ndarray:
    """(rows, columns, 1) float32 horizontal gradient of a frame's grey levels on the cylinder.

    Only vertical edges tell a yaw: the horizon and the skirting boards match at every sideways shift.
    """
    grey = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY).astype(np.float32)
    grey = cv2.remap(grey, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if blur_px > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), blur_px)
    return cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)[:, :, None]


def _column_sums(values: np.ndarray) -> np.ndarray:
    """Cumulative sums over columns of the per-column totals (index j: columns before j)."""
    return np.concatenate([[0.0], np.cumsum(values.sum(axis=(0, 2)))])


def shift_ncc(a: np.ndarray, b: np.ndarray, max_shift: int, min_texture: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Zero-mean NCC of ``a`` and ``b`` (same shape, rows x columns x channels) for every sideways shift.

    Shift ``s`` compares column ``x`` of ``a`` with column ``x + s`` of ``b`` over the columns both
    have; returns (shifts, ncc) for the shifts up to ``max_shift`` columns (less than the width).
    A shift whose shared columns have an RMS below ``min_texture`` in either image scores -1.
    """
    rows, width, _ = a.shape
    n_fft = 2 * width
    spectrum = np.conj(np.fft.rfft(a, n=n_fft, axis=1)) * np.fft.rfft(b, n=n_fft, axis=1)
    cross = np.fft.irfft(spectrum.sum(axis=(0, 2)), n=n_fft)  # index s (or n_fft + s): sum a[x] b[x + s]
    shifts = np.arange(-max_shift, max_shift + 1)
    products = cross[shifts % n_fft]
    start_a = np.maximum(0, -shifts)
    stop_a = np.minimum(width, width - shifts)
    sum_a, sum_b = _column_sums(a), _column_sums(b)
    sq_a, sq_b = _column_sums(a * a), _column_sums(b * b)
    count = (stop_a - start_a) * rows * a.shape[2]
    total_a = sum_a[stop_a] - sum_a[start_a]
    total_b = sum_b[stop_a + shifts] - sum_b[start_a + shifts]
    covariance = products - total_a * total_b / count
    var_a = sq_a[stop_a] - sq_a[start_a] - total_a ** 2 / count
    var_b = sq_b[stop_a + shifts] - sq_b[start_a + shifts] - total_b ** 2 / count
    ncc = covariance / np.sqrt(np.maximum(var_a * var_b, 1e-12))
    blank = np.minimum(var_a, var_b) < min_texture ** 2 * count
    return shifts, np.where(blank, -1.0, ncc)


def match_pair(a: np.ndarray, b: np.ndarray, max_shift: int, max_pitch_px: int,
               min_texture: float = 0.0) -> tuple[float, float, int]:
    """Best sideways shift of ``b`` against ``a`` (columns, sub-column), its NCC and the pitch (rows)."""
    rows = a.shape[0]
    best = (-math.inf, 0.0, 0)
    for pitch in range(-max_pitch_px, max_pitch_px + 1):
        top, bottom = max(0, -pitch), min(rows, rows - pitch)
        shifts, ncc = shift_ncc(a[top:bottom], b[top + pitch:bottom + pitch], max_shift, min_texture)
        k = int(np.argmax(ncc))
        if ncc[k] > best[0]:
            offset = 0.0
            if 0 < k < len(ncc) - 1:  # parabola through the peak and its neighbours
                curvature = ncc[k - 1] - 2.0 * ncc[k] + ncc[k + 1]
                if curvature < 0:
                    offset = 0.5 * (ncc[k - 1] - ncc[k + 1]) / curvature
            best = (float(ncc[k]), float(shifts[k]) + offset, pitch)
    ncc_best, shift, pitch = best
    return shift, ncc_best, pitch


# ---------------------------------------------------------------- a run

def search_columns(dt_s: float, geometry: CameraGeometry, config: OdometryConfig) -> int:
    """Widest shift searched for frames ``dt_s`` apart: the fastest turn, within the overlap the NCC needs."""
    widest_deg = max(config.max_yaw_rate_dps * abs(dt_s), config.min_search_deg)
    overlap_limit = geometry.width_px - max(2, math.ceil(config.min_overlap_frac * geometry.width_px))
    return min(math.ceil(widest_deg / geometry.deg_per_column) + 1, overlap_limit)


def match_frames(frames: Sequence[np.ndarray], t_s: np.ndarray, geometry: CameraGeometry,
                 config: OdometryConfig) -> list[PairMatch]:
    """Every pair up to ``config.baselines`` frames apart."""
    maps = geometry.cylinder_maps()
    images = [gradient_image(f, maps, config.blur_px) for f in frames]
    matches = []
    for second in range(1, len(images)):
        for first in range(max(0, second - config.baselines), second):
            max_shift = search_columns(t_s[second] - t_s[first], geometry, config)
            shift, ncc, pitch = match_pair(images[first], images[second], max_shift, config.max_pitch_px,
                                            config.min_texture)
            matches.append(PairMatch(first, second, shift * geometry.deg_per_column, ncc, pitch))
    return matches


def _segments(n: int, edges: list[PairMatch]) -> np.ndarray:
    """Segment number of each frame: frames joined by a chain of edges share one, in order of their
    first frame (-1: a frame no edge touches)."""
    if not edges:
        return np.full(n, -1)
    first, second = np.array([[e.first, e.second] for e in edges]).T
    graph = csr_matrix((np.ones(len(edges)), (first, second)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    touched = np.zeros(n, dtype=bool)
    touched[first] = touched[second] = True
    segment = np.full(n, -1)
    for number, label in enumerate(dict.fromkeys(labels[touched])):
        segment[labels == label] = number
    return segment


def kept_matches(matches: list[PairMatch], config: OdometryConfig) -> list[PairMatch]:
    """The confident pairs (``min_ncc``) and the weaker ones a triangle of frames vouches for (``min_weak_ncc``)."""
    usable = {(m.first, m.second): m for m in matches if m.ncc >= config.min_weak_ncc}

    def closes(a: int, b: int, c: int) -> bool:
        ab, bc, ac = usable.get((a, b)), usable.get((b, c)), usable.get((a, c))
        return (ab is not None and bc is not None and ac is not None
                and abs(ab.yaw_deg + bc.yaw_deg - ac.yaw_deg) <= config.outlier_deg)

    kept = []
    for m in matches:
        near = range(m.first - config.baselines, m.second + config.baselines + 1)  # the frames pairs reach
        if m.ncc >= config.min_ncc or (m.ncc >= config.min_weak_ncc and any(
                closes(*sorted((m.first, m.second, c))) for c in near if c not in (m.first, m.second))):
            kept.append(m)
    return kept


def solve_yaw(n: int, matches: list[PairMatch], config: OdometryConfig) -> tuple[np.ndarray, np.ndarray]:
    """Yaw of every frame from the confident pairs (Huber-weighted least squares), and the segments.

    Each segment's first frame is its zero; frames no confident pair reaches are NaN.
    """
    edges = kept_matches(matches, config)
    segment = _segments(n, edges)
    yaw = np.full(n, np.nan)
    for s in range(segment.max() + 1):
        nodes = np.flatnonzero(segment == s)
        column = {node: k for k, node in enumerate(nodes)}
        own = [e for e in edges if segment[e.first] == s]
        rows = np.arange(len(own))
        measured = np.array([e.yaw_deg for e in own])
        design = csr_matrix((np.r_[-np.ones(len(own)), np.ones(len(own))],
                             (np.r_[rows, rows], [column[e.first] for e in own] + [column[e.second] for e in own])),
                            shape=(len(own), len(nodes)))[:, 1:]  # the segment's first frame is the zero
        confidence = np.array([e.ncc for e in own]) ** 2
        weights = confidence.copy()
        for _ in range(10):  # iteratively reweighted least squares, Huber
            weighted = design.multiply(weights[:, None]).tocsr()
            normal = (design.T @ weighted).tocsc()
            solution = np.atleast_1d(spsolve(normal, weighted.T @ measured))
            residual = np.abs(design @ solution - measured)
            weights = confidence * np.minimum(1.0, config.huber_deg / np.maximum(residual, 1e-9))
        yaw[nodes] = np.r_[0.0, solution]
    return yaw, segment


def rate_windows(segment: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """First and last frame of each frame's rate window: up to ``window`` intervals around it, in its segment.

    The span is kept even where it can be (whole pairs of the 2019 car's frames); -1 where no window exists.
    """
    n = len(segment)
    first, last = np.full(n, -1), np.full(n, -1)
    half = window // 2
    for i in range(n):
        if segment[i] < 0:
            continue
        near = np.flatnonzero(segment[max(0, i - half):i + half + 1] == segment[i]) + max(0, i - half)
        lo, hi = near[0], near[-1]
        if (hi - lo) % 2 and len(near) > 2:
            lo, hi = (near[1], hi) if i - lo > hi - i else (lo, near[-2])
        if hi > lo:
            first[i], last[i] = lo, hi
    return first, last


def window_rates(t_s: np.ndarray, yaw_deg: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Heading change from frame ``first`` to ``last`` over their time, per frame (NaN without a window)."""
    rate = np.full(len(t_s), np.nan)
    ok = (first >= 0) & (last > first)
    ok[ok] = t_s[last[ok]] > t_s[first[ok]]
    rate[ok] = (yaw_deg[last[ok]] - yaw_deg[first[ok]]) / (t_s[last[ok]] - t_s[first[ok]])
    return rate


def estimate_yaw(frames: Sequence[np.ndarray], t_s: Sequence[float], perception: Optional[PerceptionParams] = None,
                 config: OdometryConfig = OdometryConfig()) -> YawTrack:
    """The yaw track of (N, H, W, 3) uint8 RGB ``frames`` captured (or logged) at ``t_s``.

    ``perception`` gives Eq. 13's field of view (the ``paper`` preset's when None).
    """
    frames = np.asarray(frames)
    t_s = np.asarray(t_s, dtype=float)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise ValueError(f"frames: expected (N, H, W, 3) uint8 RGB, got {frames.shape} {frames.dtype}")
    if len(t_s) != len(frames):
        raise ValueError(f"t_s: {len(t_s)} times for {len(frames)} frames")
    if not np.all(np.isfinite(t_s)):
        raise ValueError("t_s: times must be finite")
    geometry = CameraGeometry.from_perception(perception or PerceptionParams(), frames.shape[2], frames.shape[1])
    matches = match_frames(frames, t_s, geometry, config)
    yaw, segment = solve_yaw(len(frames), matches, config)
    first, last = rate_windows(segment, config.window_frames)
    rate = window_rates(t_s, yaw, first, last)
    n = len(frames)
    pair_yaw = np.full(n, np.nan)
    joined = (segment[1:] == segment[:-1]) & (segment[1:] >= 0)
    pair_yaw[1:][joined] = np.diff(yaw)[joined]
    pair_ncc = np.full(n, np.nan)
    consistent = np.zeros(n, dtype=bool)
    kept = {(m.first, m.second) for m in kept_matches(matches, config)}
    for m in matches:
        if m.second - m.first == 1:
            pair_ncc[m.second] = m.ncc
            consistent[m.second] = ((m.first, m.second) in kept and joined[m.first]
                                    and abs(pair_yaw[m.second] - m.yaw_deg) <= config.outlier_deg)
    return YawTrack(t_s, yaw, segment, rate, first, last, pair_yaw, pair_ncc, consistent, matches)
