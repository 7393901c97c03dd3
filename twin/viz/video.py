"""Side-by-side run videos: overhead view, onboard camera, target mask and a text panel.

Frames are composed with numpy and OpenCV (text) and streamed to an H.264 MP4 with
mediapy. mediapy runs the ffmpeg that imageio-ffmpeg ships (pinned below 0.8: its
ffmpeg 9 breaks ``mediapy.read_video``) unless ``ffmpeg`` is on PATH.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Mapping, Optional, Sequence

import cv2
import mediapy
import numpy as np

PANEL_BG = 24
TEXT_COLOR = (235, 235, 235)
MASK_COLOR = np.array([255, 220, 0], np.uint8)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def use_ffmpeg() -> None:
    """Point mediapy at an ffmpeg: the one on PATH, else imageio-ffmpeg's."""
    if shutil.which("ffmpeg"):
        return
    import imageio_ffmpeg

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


def upscale(image: np.ndarray, height: int) -> np.ndarray:
    """Nearest-neighbour upscale of an (h, w[, 3]) image to ``height`` rows, keeping the aspect."""
    factor = max(1, height // image.shape[0])
    return np.repeat(np.repeat(image, factor, axis=0), factor, axis=1)


def mask_image(mask: Optional[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """The target mask as an RGB image (ball pixels yellow on black)."""
    out = np.zeros(shape + (3,), np.uint8)
    if mask is not None:
        out[mask] = MASK_COLOR
    return out


def _fmt(value: float, spec: str) -> str:
    return "-" if value is None or not np.isfinite(value) else format(value, spec)


def text_lines(row: Mapping[str, float], frame_rate_hz: float) -> list[str]:
    """The text panel of one telemetry row (controller columns, plus truth when present)."""
    visible = bool(row["visible"])
    lines = [
        f"frame {int(row['frame'])}   t {row['t_s']:.2f} s",
        f"frame rate {_fmt(frame_rate_hz, '.1f')} Hz",
        f"duty L {row['duty_left']:.2f}  R {row['duty_right']:.2f}",
        f"visible {'yes' if visible else 'no'}   coasting {'yes' if row['coasting'] else 'no'}",
        f"filter {'on' if row['kalman_on'] else 'off'}: {row['kf_range_m']:.2f} m {row['kf_angle_deg']:+.1f} deg",
        "raw: " + (f"{row['range_m']:.2f} m {row['angle_deg']:+.1f} deg" if visible else "-"),
        f"area {int(row['area_px'])} px",
    ]
    if "true_range_m" in row:
        lines.append(f"true: {row['true_range_m']:.2f} m {row['true_angle_deg']:+.1f} deg")
    return lines


def text_panel(lines: Sequence[str], height: int, width: int = 260) -> np.ndarray:
    """Dark panel with one line of text per entry."""
    panel = np.full((height, width, 3), PANEL_BG, np.uint8)
    step = max(14, min(26, height // max(1, len(lines))))
    for i, line in enumerate(lines):
        cv2.putText(panel, line, (8, 18 + i * step), FONT, 0.42, TEXT_COLOR, 1, cv2.LINE_AA)
    return panel


def compose(overhead: np.ndarray, onboard: np.ndarray, mask: Optional[np.ndarray],
            lines: Sequence[str]) -> np.ndarray:
    """One video frame: overhead | onboard (upscaled) | mask | text, all ``overhead``'s height."""
    height = overhead.shape[0]
    cam = upscale(onboard, height)
    msk = upscale(mask_image(mask, onboard.shape[:2]), height)
    parts = [overhead, _fit(cam, height), _fit(msk, height), text_panel(lines, height)]
    frame = np.concatenate(parts, axis=1)
    return frame[: frame.shape[0] // 2 * 2, : frame.shape[1] // 2 * 2]  # H.264 wants even sizes


def _fit(image: np.ndarray, height: int) -> np.ndarray:
    """Pad (or crop) an image to ``height`` rows."""
    if image.shape[0] >= height:
        return image[:height]
    pad = np.zeros((height - image.shape[0],) + image.shape[1:], np.uint8)
    return np.concatenate([image, pad], axis=0)


class RunVideo:
    """Streams composed frames into an MP4 at ``fps``.

    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "v.mp4")
    >>> with RunVideo(path, fps=10) as v:
    ...     v.add(np.zeros((60, 80, 3), np.uint8), np.zeros((60, 80, 3), np.uint8), None, ["hi"])
    >>> os.path.getsize(path) > 0
    True
    """

    def __init__(self, path: str | Path, fps: float) -> None:
        use_ffmpeg()
        self.path = Path(path)
        self.fps = float(fps)
        self._writer: Optional[mediapy.VideoWriter] = None
        self.frames = 0

    def add(self, overhead: np.ndarray, onboard: np.ndarray, mask: Optional[np.ndarray],
            lines: Sequence[str]) -> None:
        frame = compose(overhead, onboard, mask, lines)
        if self._writer is None:
            self._writer = mediapy.VideoWriter(self.path, shape=frame.shape[:2], fps=self.fps)
            self._writer.__enter__()
        self._writer.add_image(frame)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.__exit__(None, None, None)
            self._writer = None

    def __enter__(self) -> "RunVideo":
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self.close()
            return
        try:
            self.close()
        except (RuntimeError, OSError):  # ffmpeg, stopped by the same Ctrl-C, must not hide the first error
            self._writer = None
