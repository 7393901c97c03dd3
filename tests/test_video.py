"""twin/viz/video.py: the 720p layout puts each panel in its slot under its title, and the MP4 read back
with OpenCV has the right count, size and rate."""
import numpy as np
import pytest

from tests.videos import read_video
from twin.viz.panels import TITLE_BG, TITLE_HEIGHT_PX
from twin.viz.video import (
    FRAME_PANEL_SIZE_PX,
    HALF_WIDTH_PX,
    LOG_SIZE_PX,
    OVERHEAD_SIZE_PX,
    VIDEO_SIZE_PX,
    RunVideo,
    compose,
)

SLOTS = {  # (top, left) of each title bar, and the size under it
    "overhead": ((0, 0), OVERHEAD_SIZE_PX),
    "left frame": ((0, HALF_WIDTH_PX), FRAME_PANEL_SIZE_PX),
    "right frame": ((0, HALF_WIDTH_PX + FRAME_PANEL_SIZE_PX[1]), FRAME_PANEL_SIZE_PX),
    "log": ((FRAME_PANEL_SIZE_PX[0] + TITLE_HEIGHT_PX, HALF_WIDTH_PX), LOG_SIZE_PX),
}


def _panels(values=(40, 80, 120, 160), titles=("Overhead", "Camera", "Mask", "Log")):
    sizes = [size for _, size in SLOTS.values()]
    return [(title, np.full(size + (3,), value, np.uint8)) for title, value, size in zip(titles, values, sizes)]


def test_compose_fills_each_slot_under_a_titled_bar():
    frame = compose(*_panels())
    assert frame.shape == VIDEO_SIZE_PX + (3,) == (720, 1280, 3)
    for ((top, left), (height, width)), value in zip(SLOTS.values(), (40, 80, 120, 160)):
        body = frame[top + TITLE_HEIGHT_PX:top + TITLE_HEIGHT_PX + height, left:left + width]
        assert body.shape[:2] == (height, width) and np.all(body == value)
        bar = frame[top:top + TITLE_HEIGHT_PX, left:left + width].astype(int)
        text = np.any(np.abs(bar - TITLE_BG) > 60, axis=2)
        assert text.sum() > 80  # the title's letters on the bar
    blank = compose(*_panels(titles=("", "", "", "")))
    assert np.all(blank[:TITLE_HEIGHT_PX, :HALF_WIDTH_PX] == TITLE_BG)  # no title, no text: the check can fail


def test_compose_fits_a_wrong_sized_panel_to_its_slot():
    panels = _panels()
    panels[1] = ("Camera", np.full((10, 10, 3), 255, np.uint8))
    frame = compose(*panels)
    (top, left), (height, width) = SLOTS["left frame"]
    body = frame[top + TITLE_HEIGHT_PX:top + TITLE_HEIGHT_PX + height, left:left + width]
    assert np.all(body[:10, :10] == 255) and np.all(body[10:] == 0)


def test_video_round_trip(tmp_path):
    path = tmp_path / "run.mp4"
    n, fps = 12, 10
    with RunVideo(path, fps=fps) as video:
        for i in range(n):
            frame = compose(*_panels(values=(40, 20 * i, 120, 160)))
            video.add(frame)
    frames, got_fps = read_video(path)
    assert len(frames) == n == video.frames and got_fps == pytest.approx(fps)
    assert frames[0].shape == VIDEO_SIZE_PX + (3,)
    (top, left), (height, width) = SLOTS["left frame"]
    changing = [f[top + TITLE_HEIGHT_PX + 20:top + height, left + 20:left + width - 20].astype(int) for f in frames]
    assert abs(changing[-1].mean() - changing[0].mean()) > 150  # the panel that changes, changes
    still = [f[60:OVERHEAD_SIZE_PX[0], 20:HALF_WIDTH_PX - 20].astype(int) for f in frames]
    assert abs(still[-1].mean() - still[0].mean()) < 3  # the one that holds, holds
