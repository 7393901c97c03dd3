"""Per-frame detection of the truck's yellow ball and of the follower in an overhead video.

The ball is over-exposed in these clips: a near-white disc with a yellow-green rim, green at
least as bright as red (the sunlit wood is red above green, the couch blue above green).
Candidates are round blobs of that colour (aspect and fill of a disc) that differ from the clip's
median background; the one nearest the track's prediction wins, so the sun patches (static, striped)
and the ball's reflection in the glossy floor are rejected by motion, shape and continuity.
The follower is the moving blob (difference to
the clip's median background) nearest its own prediction, away from the truck, joined with its other fragments
(a car whose dark parts match the floor, or its reflection, shows as several blobs).
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Callable, Iterator, Optional

import cv2
import numpy as np

os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
"""FFmpeg's own complaints about a broken file ("moov atom not found") stay quiet:
the ValueError says it in one line."""

BALL_GREEN_OVER_BLUE = 12
"""Green minus blue of a ball pixel (0-255): the rim is yellow-green, the white core still leans yellow."""
BALL_GREEN_MIN = 150
BALL_RED_OVER_GREEN_MAX = 10
"""Red may exceed green by at most this: the sunlit floor's red lead is larger."""
BALL_ASPECT_MAX = 1.7
"""Width/height of a disc's box, with motion blur along the path."""
BALL_FILL_MIN = 0.45
"""Blob area over its box's: 0.785 for a disc, less for stripes and specks."""
BALL_AREA_PX = (12, 6000)
FOREGROUND_DIFF = 45
"""Largest channel difference to the background that counts as moving (0-255)."""
FOLLOWER_AREA_PX = (150, 40000)
FOLLOWER_FULL_AREA_PX = 2000.0
"""A follower blob of this area or more has confidence 1 (the car at the far end of the room is about 1500)."""
BACKGROUND_FRAMES = 41
MOVING_FRACTION = 0.5
"""A ball candidate's centre patch must differ from the background this much (the sun patches do not)."""
GATE_GROWTH_MAX = 4
"""The search radius grows with each missed frame up to this many gates."""
SIZE_RATIO_MAX = 1.6
"""Between frames the ball's diameter changes by far less (the truck moves under 2 cm a frame)."""


@dataclasses.dataclass(frozen=True)
class Blob:
    """A detection in pixels: centre (u, v), diameter (ball) or box bottom (follower), and a 0-1 confidence."""

    u_px: float
    v_px: float
    size_px: float
    bottom_px: float
    confidence: float


def read_frames(video: str | Path) -> Iterator[tuple[int, float, np.ndarray]]:
    """(index, time in s from the clip's first frame, BGR frame) for every frame of ``video``."""
    capture = cv2.VideoCapture(str(video))
    if not capture.isOpened():
        raise ValueError(f"{video}: cannot open as a video")
    fps = capture.get(cv2.CAP_PROP_FPS)
    if not fps or not math.isfinite(fps) or fps <= 0:
        raise ValueError(f"{video}: no frame rate in the video")
    index = 0
    try:
        while True:
            ok, frame = capture.read()
            if not ok:
                break
            yield index, index / fps, frame
            index += 1
    finally:
        capture.release()
    if index == 0:
        raise ValueError(f"{video}: no frames could be decoded")


def ball_mask(frame: np.ndarray) -> np.ndarray:
    """Pixels of the ball's colour (bool, same height and width as the BGR ``frame``)."""
    b, g, r = (frame[..., k].astype(np.int16) for k in range(3))
    return (g - b > BALL_GREEN_OVER_BLUE) & (g > BALL_GREEN_MIN) & (r - g <= BALL_RED_OVER_GREEN_MAX)


def _components(mask: np.ndarray, area_px: tuple[int, int]) -> list[tuple[float, float, int, int, int, int, int]]:
    """(cx, cy, x, y, w, h, area) of the connected components of ``mask`` within ``area_px``."""
    count, _, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    out = []
    for k in range(1, count):
        x, y, w, h, area = (int(s) for s in stats[k])
        if area_px[0] <= area <= area_px[1]:
            out.append((float(centroids[k][0]), float(centroids[k][1]), x, y, w, h, area))
    return out


def ball_candidates(frame: np.ndarray, roi: np.ndarray) -> list[Blob]:
    """Disc-shaped blobs of the ball's colour inside the floor region ``roi`` (bool mask).

    The over-exposed core can fall outside the colour test, leaving a ring: each blob is judged by its
    convex hull (a crescent or a ring counts as its disc).
    """
    mask = ball_mask(frame) & roi
    mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out = []
    for contour in contours:
        x, y, w, h = cv2.boundingRect(contour)
        area = max(cv2.contourArea(cv2.convexHull(contour)), float(len(contour)))
        if not BALL_AREA_PX[0] <= area <= BALL_AREA_PX[1]:
            continue
        aspect = max(w, h) / min(w, h)
        fill = area / (w * h)
        if aspect > BALL_ASPECT_MAX or fill < BALL_FILL_MIN:
            continue
        moments = cv2.moments(contour)
        u, v = (moments["m10"] / moments["m00"],
                moments["m01"] / moments["m00"]) if moments["m00"] else (x + w / 2, y + h / 2)
        roundness = min(1.0, fill / (math.pi / 4)) / aspect
        out.append(Blob(u, v, 0.5 * (w + h), float(y + h), roundness))
    return out


def polygon_mask(shape: tuple[int, int], polygon_px: np.ndarray) -> np.ndarray:
    """A bool mask of ``shape`` (rows, columns), True inside ``polygon_px`` ((N, 2) of u, v)."""
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(polygon_px).astype(np.int32)], 1)
    return mask > 0


def median_background(video: str | Path, count: int = BACKGROUND_FRAMES) -> np.ndarray:
    """The per-pixel median of ``count`` frames spread over the clip: the room without what moves."""
    capture = cv2.VideoCapture(str(video))
    total = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    frames = []
    for index in np.linspace(0, max(total - 1, 0), count).astype(int):
        capture.set(cv2.CAP_PROP_POS_FRAMES, int(index))
        ok, frame = capture.read()
        if ok:
            frames.append(frame)
    capture.release()
    if not frames:
        raise ValueError(f"{video}: no frames could be decoded")
    return np.median(np.stack(frames), axis=0).astype(np.uint8)


def foreground_mask(frame: np.ndarray, background: np.ndarray, roi: np.ndarray) -> np.ndarray:
    """Pixels that differ from ``background`` (what moves, or stood still for less than half the clip)."""
    diff = np.abs(frame.astype(np.int16) - background.astype(np.int16)).max(axis=2) > FOREGROUND_DIFF
    return (diff & roi)


def moving_only(blobs: list[Blob], foreground: np.ndarray) -> list[Blob]:
    """``blobs`` whose centre's neighbourhood is mostly ``foreground``: a sunlit knot of the floor is not."""
    out = []
    for blob in blobs:
        half = max(2, int(blob.size_px / 4))
        u, v = int(round(blob.u_px)), int(round(blob.v_px))
        patch = foreground[max(v - half, 0):v + half + 1, max(u - half, 0):u + half + 1]
        if patch.size and patch.mean() >= MOVING_FRACTION:
            out.append(blob)
    return out


def foreground_blobs(foreground: np.ndarray) -> list[Blob]:
    """Moving blobs of a :func:`foreground_mask`, cleaned of specks and holes."""
    mask = cv2.morphologyEx(foreground.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((9, 9), np.uint8))
    return [Blob(cx, cy, math.sqrt(area), float(y + h), min(1.0, area / FOLLOWER_FULL_AREA_PX))
            for cx, cy, x, y, w, h, area in _components(mask > 0, FOLLOWER_AREA_PX)]


def union(blobs: list[Blob]) -> Blob:
    """One :func:`foreground_blobs` blob of several fragments: the centre of their pooled area (each one's area is
    its ``size_px`` squared), the lowest bottom, the confidence of the pooled area."""
    if not blobs:
        raise ValueError("union of no blobs")
    area = np.array([blob.size_px ** 2 for blob in blobs])
    u, v = (float(np.sum(area * [getattr(blob, k) for blob in blobs]) / area.sum()) for k in ("u_px", "v_px"))
    return Blob(u, v, math.sqrt(float(area.sum())), max(blob.bottom_px for blob in blobs),
                min(1.0, float(area.sum()) / FOLLOWER_FULL_AREA_PX))


class Tracker:
    """Nearest-to-prediction association with a constant-velocity prediction and a growing gate."""

    def __init__(self, start_px: tuple[float, float], gate_px: float, size_px: Optional[float] = None) -> None:
        """``size_px``: the object's size at the start;
        then blobs of more than SIZE_RATIO_MAX times it, or less, are not it."""
        self.size_px = size_px
        self.position = np.array(start_px, float)
        self.velocity = np.zeros(2)
        self.gate_px = gate_px
        self.missed = 0

    def estimate(self) -> Optional[Blob]:
        """Where the track is now (its last sighting, or its coast since), with its size; None without a size."""
        if self.size_px is None:
            return None
        return Blob(float(self.position[0]), float(self.position[1]), self.size_px, math.nan, 0.0)

    def update(self, blobs: list[Blob], merge: Optional[Callable[[Blob], Optional[Blob]]] = None) -> Optional[Blob]:
        """The blob this track takes in this frame, or None (then it coasts); ``merge`` turns the nearest blob into
        what is taken (e.g. its :func:`union` with its fragments), or refuses it with None."""
        predicted = self.position + self.velocity
        gate = max(self.gate_px, 2 * (self.size_px or 0)) * min(1 + self.missed, GATE_GROWTH_MAX)
        best, best_cost = None, math.inf
        for blob in blobs:
            distance = math.hypot(blob.u_px - predicted[0], blob.v_px - predicted[1])
            if self.size_px is not None and not 1 / SIZE_RATIO_MAX <= blob.size_px / self.size_px <= SIZE_RATIO_MAX:
                continue
            if distance <= gate:
                cost = distance / gate - 0.5 * blob.confidence
                if cost < best_cost:
                    best, best_cost = blob, cost
        if best is not None and merge is not None:
            best = merge(best)
        if best is None:
            self.missed += 1
            self.position = predicted
            self.velocity *= 0.8
            return None
        new = np.array([best.u_px, best.v_px])
        self.velocity = 0.5 * self.velocity + 0.5 * (new - self.position) / (1 + self.missed)
        self.position, self.missed = new, 0
        if self.size_px is not None:
            self.size_px = 0.7 * self.size_px + 0.3 * best.size_px
        return best
