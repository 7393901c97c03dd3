"""Run videos: four titled panels in a 1280x720 frame, streamed to an H.264 MP4 with mediapy.

The overhead view fills the left half; the onboard camera and the mask sit top right, the log
under them. mediapy runs the ffmpeg that imageio-ffmpeg ships (pinned below 0.8: its ffmpeg 9
breaks ``mediapy.read_video``) unless ``ffmpeg`` is on PATH.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Optional

import mediapy
import numpy as np

from twin.viz.panels import FRAME_SCALE, TITLE_HEIGHT_PX, title_bar

VIDEO_SIZE_PX = (720, 1280)
"""(height, width) of a video frame: 720p, which a phone shows well."""
HALF_WIDTH_PX = VIDEO_SIZE_PX[1] // 2
OVERHEAD_SIZE_PX = (VIDEO_SIZE_PX[0] - TITLE_HEIGHT_PX, HALF_WIDTH_PX)
"""(height, width) of the overhead view under its title."""
FRAME_PANEL_SIZE_PX = (60 * FRAME_SCALE, HALF_WIDTH_PX // 2)
"""(height, width) of each of the two frame panels (the 80x60 frame, ``FRAME_SCALE`` times larger)."""
LOG_SIZE_PX = (VIDEO_SIZE_PX[0] - FRAME_PANEL_SIZE_PX[0] - 2 * TITLE_HEIGHT_PX, HALF_WIDTH_PX)
ENCODER_ARGS = ("-preset", "veryfast")
"""x264 at its 'veryfast' preset: a third of 'medium''s time for these frames, a little larger files."""


def use_ffmpeg() -> None:
    """Point mediapy at an ffmpeg: the one on PATH, else imageio-ffmpeg's."""
    if shutil.which("ffmpeg"):
        return
    import imageio_ffmpeg

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


use_ffmpeg()  # at import: mediapy.read_video of a run's video works in whatever imports this module


def compose(overhead: tuple[str, np.ndarray], left_frame: tuple[str, np.ndarray],
            right_frame: tuple[str, np.ndarray], log: tuple[str, np.ndarray]) -> np.ndarray:
    """One ``VIDEO_SIZE_PX`` frame from four (title, image) panels: the overhead view on the left, two
    frame panels top right, the log under them. Each image is fitted to its slot."""
    frame = np.zeros(VIDEO_SIZE_PX + (3,), np.uint8)
    frame_w = FRAME_PANEL_SIZE_PX[1]
    slots = ((overhead, 0, 0, OVERHEAD_SIZE_PX), (left_frame, 0, HALF_WIDTH_PX, FRAME_PANEL_SIZE_PX),
             (right_frame, 0, HALF_WIDTH_PX + frame_w, FRAME_PANEL_SIZE_PX),
             (log, FRAME_PANEL_SIZE_PX[0] + TITLE_HEIGHT_PX, HALF_WIDTH_PX, LOG_SIZE_PX))
    for (title, image), top, left, (height, width) in slots:
        frame[top:top + TITLE_HEIGHT_PX, left:left + width] = title_bar(title, width)
        h, w = min(height, image.shape[0]), min(width, image.shape[1])
        frame[top + TITLE_HEIGHT_PX:top + TITLE_HEIGHT_PX + h, left:left + w] = image[:h, :w]
    return frame


class RunVideo:
    """Streams ``VIDEO_SIZE_PX`` frames into an MP4 at ``fps``.

    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "v.mp4")
    >>> with RunVideo(path, fps=10) as v:
    ...     v.add(np.zeros(VIDEO_SIZE_PX + (3,), np.uint8))
    >>> os.path.getsize(path) > 0
    True
    """

    def __init__(self, path: str | Path, fps: float) -> None:
        self.path = Path(path)
        self.fps = float(fps)
        self._writer: Optional[mediapy.VideoWriter] = None
        self.frames = 0

    def add(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 frame; every frame must have the first one's size."""
        if self._writer is None:
            self._writer = mediapy.VideoWriter(self.path, shape=frame.shape[:2], fps=self.fps, ffmpeg_args=ENCODER_ARGS)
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
