"""The video's panels beside the overhead view: the onboard camera with Eq. 10's peak and the mask's
centroid marked, the mask of Eq. 11 with its search window R_s, and the log, whose values change
colour when the ball is lost or the filter coasts; each panel under a title bar."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Mapping, Optional, Sequence

import cv2
import numpy as np

from controller.params import PerceptionParams
from controller.perception import detect, score_map, search_radius_px

RGB = tuple[int, int, int]
FONT = cv2.FONT_HERSHEY_SIMPLEX
TITLE_FONT = cv2.FONT_HERSHEY_DUPLEX
TITLE_HEIGHT_PX = 30
TITLE_BG: RGB = (48, 48, 56)
PANEL_BG: RGB = (24, 24, 28)
TEXT: RGB = (235, 235, 235)
DIM: RGB = (150, 150, 150)
SEEN: RGB = (110, 220, 110)
COASTING: RGB = (255, 170, 40)
LOST: RGB = (255, 80, 80)
PEAK_COLOR: RGB = (255, 40, 40)
CENTROID_COLOR: RGB = (40, 220, 255)
WINDOW_COLOR: RGB = (255, 255, 255)
MASK_COLOR: RGB = (255, 220, 0)
SHEET_COLOR: RGB = (255, 60, 255)
"""The raised sheet, in the overhead view and the figures."""
DUTY_COLOR: RGB = (120, 160, 255)
FRAME_SCALE = 4
"""The 80x60 onboard frame is drawn this many times larger (nearest neighbour)."""
LINE_STEP_PX = 34


@functools.lru_cache(maxsize=32)
def _title_bar(title: str, width_px: int) -> np.ndarray:
    bar = np.full((TITLE_HEIGHT_PX, width_px, 3), TITLE_BG, np.uint8)
    cv2.putText(bar, title, (10, TITLE_HEIGHT_PX - 9), TITLE_FONT, 0.6, TEXT, 1, cv2.LINE_AA)
    bar.flags.writeable = False
    return bar


def title_bar(title: str, width_px: int) -> np.ndarray:
    """A dark bar ``TITLE_HEIGHT_PX`` high with ``title`` in it (read-only: drawn once per title and width)."""
    return _title_bar(title, width_px)


@dataclass(frozen=True)
class FrameMarks:
    """What the perception found in one frame, in its pixels (column, row), 0-based."""

    peak_px: Optional[tuple[int, int]]
    """Eq. 10's peak, when its score reaches p_min."""
    centroid_px: Optional[tuple[float, float]]
    """The mask's centroid, when it has pixels."""
    radius_px: float
    """Eq. 11's R_s."""
    metric: str
    mask: np.ndarray


def frame_marks(frame: np.ndarray, perception: PerceptionParams, mask: Optional[np.ndarray] = None) -> FrameMarks:
    """The peak of Eq. 10 found again in ``frame``, and the centroid of ``mask`` (the logged one; else
    Eq. 11's, found again)."""
    height, width = frame.shape[:2]
    score, scale = score_map(frame, perception.color)
    row, col = divmod(int(np.argmax(score)), width)
    peak = (col, row) if score[row, col] / scale >= perception.p_min else None
    if mask is None:
        mask = detect(frame, perception, with_mask=True).mask
    centroid = None
    if mask.any():
        rows, cols = np.nonzero(mask)
        centroid = (float(cols.mean()), float(rows.mean()))
    return FrameMarks(peak, centroid, search_radius_px(perception, width, height), perception.mask_metric,
                      mask.astype(bool))


def _px(point: tuple[float, float], scale: int) -> tuple[int, int]:
    """The centre of pixel ``point`` in an image ``scale`` times larger."""
    return int(round((point[0] + 0.5) * scale)), int(round((point[1] + 0.5) * scale))


def _enlarge(image: np.ndarray, scale: int) -> np.ndarray:
    return np.ascontiguousarray(np.repeat(np.repeat(image, scale, axis=0), scale, axis=1))


def _mark(image: np.ndarray, marks: FrameMarks, scale: int) -> None:
    """The peak a red cross, the centroid a cyan ring, both edged in black to stand out on any pixel."""
    for color, thick in (((0, 0, 0), 4), (PEAK_COLOR, 2)):
        if marks.peak_px is not None:
            cv2.drawMarker(image, _px(marks.peak_px, scale), color, cv2.MARKER_CROSS, 3 * scale, thick, cv2.LINE_AA)
    for color, thick in (((0, 0, 0), 4), (CENTROID_COLOR, 2)):
        if marks.centroid_px is not None:
            cv2.circle(image, _px(marks.centroid_px, scale), 4 * scale, color, thick, cv2.LINE_AA)


def camera_panel(frame: np.ndarray, marks: FrameMarks, scale: int = FRAME_SCALE) -> np.ndarray:
    """The frame ``scale`` times larger with the peak and the centroid marked."""
    image = _enlarge(frame, scale)
    _mark(image, marks, scale)
    return image


def mask_panel(frame: np.ndarray, marks: FrameMarks, scale: int = FRAME_SCALE) -> np.ndarray:
    """The mask in yellow on the frame darkened, the search window R_s (Eq. 11) round the peak."""
    dark = (frame // 4).astype(np.uint8)
    dark[marks.mask] = MASK_COLOR
    image = _enlarge(dark, scale)
    if marks.peak_px is not None:
        x, y = _px(marks.peak_px, scale)
        r = marks.radius_px * scale
        if marks.metric == "l1":
            diamond = np.round([[x + r, y], [x, y + r], [x - r, y], [x, y - r]]).astype(np.int32)
            cv2.polylines(image, [diamond], True, WINDOW_COLOR, 1, cv2.LINE_AA)
        else:
            cv2.circle(image, (x, y), int(round(r)), WINDOW_COLOR, 1, cv2.LINE_AA)
    _mark(image, marks, scale)
    return image


@dataclass(frozen=True)
class LogLine:
    """One line of the log panel: a label, and its value in a colour."""

    label: str
    value: str
    color: RGB = TEXT


def fmt(value: Optional[float], spec: str) -> str:
    """``value`` formatted, or ``-`` when missing or not finite."""
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def sighting(row: Mapping[str, float]) -> str:
    """The measured range and angle of a row, or ``no ball``."""
    if not bool(row["visible"]):
        return "no ball"
    return f"{fmt(row['range_m'], '.2f')} m  {fmt(row['angle_deg'], '+5.1f')} deg"


def log_lines(row: Mapping[str, float], frame_rate_hz: float) -> list[LogLine]:
    """The log panel of one telemetry row: time, the ball, the filter, truth when present, the mask."""
    visible, coasting, kalman = bool(row["visible"]), bool(row["coasting"]), bool(row["kalman_on"])
    if kalman:
        state, state_color = ("coasting", COASTING) if coasting else (("tracking", SEEN) if visible else ("lost", LOST))
    else:
        state, state_color = "off: steering on the raw measurement", DIM
    estimate = COASTING if coasting else (TEXT if kalman else DIM)
    lines = [
        LogLine("time", f"{row['t_s']:.2f} s   frame {int(row['frame'])}   {fmt(frame_rate_hz, '.1f')} Hz"),
        LogLine("ball", "seen" if visible else "LOST", SEEN if visible else LOST),
        LogLine("filter", state, state_color),
        LogLine("measured", sighting(row), TEXT if visible else LOST),
        LogLine("estimate", f"{fmt(row['kf_range_m'], '.2f')} m  {fmt(row['kf_angle_deg'], '+5.1f')} deg", estimate),
        LogLine("2 sigma", f"{fmt(2 * row['kf_sigma_range_m'], '.2f')} m  "
                           f"{fmt(2 * row['kf_sigma_angle_deg'], '5.1f')} deg", estimate),
    ]
    if "true_range_m" in row:
        lines.append(LogLine("true", f"{row['true_range_m']:.2f} m  {row['true_angle_deg']:+5.1f} deg", DIM))
    lines.append(LogLine("mask", f"{int(row['area_px'])} px, peak score {fmt(row['peak_score'], '.2f')}",
                         TEXT if visible else LOST))
    return lines


def draw_lines(panel: np.ndarray, lines: Sequence[LogLine], top_px: int = 32) -> int:
    """Label and value columns from ``top_px`` down; returns the row below the last line."""
    for i, line in enumerate(lines):
        y = top_px + i * LINE_STEP_PX
        cv2.putText(panel, line.label, (16, y), FONT, 0.6, DIM, 1, cv2.LINE_AA)
        cv2.putText(panel, line.value, (126, y), FONT, 0.65, line.color, 1 if line.color == TEXT else 2, cv2.LINE_AA)
    return top_px + len(lines) * LINE_STEP_PX - 8


def draw_duty(panel: np.ndarray, y: int, label: str, duty: float, width_px: int = 240) -> None:
    """A duty (-1 to 1) as a bar from the left, its value beside it."""
    cv2.putText(panel, label, (16, y + 14), FONT, 0.55, DIM, 1, cv2.LINE_AA)
    x0 = 126
    cv2.rectangle(panel, (x0, y), (x0 + width_px, y + 18), (70, 70, 78), 1)
    if math.isfinite(duty):
        fill = int(round(min(abs(duty), 1.0) * width_px))
        cv2.rectangle(panel, (x0, y + 1), (x0 + fill, y + 17), DUTY_COLOR if duty >= 0 else LOST, -1)
    cv2.putText(panel, fmt(duty, "+.2f"), (x0 + width_px + 10, y + 14), FONT, 0.55, TEXT, 1, cv2.LINE_AA)


SEEN_STATE, COASTING_STATE, LOST_STATE = 0, 1, 2
STATE_COLORS = {SEEN_STATE: SEEN, COASTING_STATE: COASTING, LOST_STATE: LOST}


def ball_states(visible: np.ndarray, coasting: Optional[np.ndarray] = None) -> np.ndarray:
    """Per frame: ``SEEN_STATE``, ``COASTING_STATE`` (not seen, the filter predicting) or ``LOST_STATE``."""
    visible = np.asarray(visible, bool)
    coast = np.zeros_like(visible) if coasting is None else np.asarray(coasting, bool)
    return np.where(visible, SEEN_STATE, np.where(coast, COASTING_STATE, LOST_STATE))


def draw_timeline(panel: np.ndarray, y: int, t_s: np.ndarray, states: np.ndarray, now_s: float,
                  label: str) -> None:
    """The whole run as a strip coloured by ``ball_states``, a white cursor at ``now_s``, ``label`` under it."""
    x0, x1 = 16, panel.shape[1] - 16
    span = max(float(t_s[-1] - t_s[0]), 1e-9)
    xs = x0 + (np.append(t_s, t_s[-1]) - t_s[0]) / span * (x1 - x0)
    for i, state in enumerate(states):
        cv2.rectangle(panel, (int(xs[i]), y), (int(math.ceil(xs[i + 1])), y + 14), STATE_COLORS[int(state)], -1)
    cursor = int(round(x0 + (now_s - t_s[0]) / span * (x1 - x0)))
    cv2.rectangle(panel, (cursor - 2, y - 4), (cursor + 2, y + 18), (255, 255, 255), -1)
    cv2.putText(panel, label, (x0, y + 32), FONT, 0.45, DIM, 1, cv2.LINE_AA)


TIMELINE_KEY = "green: ball seen, orange: filter coasting, red: lost"


def log_panel(size_px: tuple[int, int], lines: Sequence[LogLine], duties: Sequence[tuple[str, float]],
              timelines: Sequence[tuple[str, np.ndarray, np.ndarray]], now_s: float) -> np.ndarray:
    """The lines, the duties as bars, then one timeline per (label, t_s, states) at the bottom."""
    panel = np.full(size_px + (3,), PANEL_BG, np.uint8)
    y = draw_lines(panel, lines)
    for label, duty in duties:
        draw_duty(panel, y, label, duty)
        y += 28
    bottom = size_px[0] - 44 * len(timelines) - 4
    for i, (label, t_s, states) in enumerate(timelines):
        draw_timeline(panel, bottom + 44 * i, t_s, states, now_s, label)
    return panel
