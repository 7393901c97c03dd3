"""twin/viz/video.py: the MP4 read back with OpenCV has the right count, size and changing panels."""
import numpy as np
import pytest

from tests.videos import read_video
from twin.viz.video import RunVideo, compose, text_lines, upscale

ROW = {"frame": 3, "t_s": 0.3, "duty_left": 0.5, "duty_right": 1.0, "visible": 1, "coasting": 0,
       "kalman_on": 1, "kf_range_m": 0.7, "kf_angle_deg": -3.0, "range_m": 0.72, "angle_deg": -3.5,
       "area_px": 20, "true_range_m": 0.69, "true_angle_deg": -2.9}


def test_upscale_is_nearest_neighbour():
    img = np.arange(12, dtype=np.uint8).reshape(3, 4)
    big = upscale(img, 12)
    assert big.shape == (12, 16) and np.array_equal(big[::4, ::4], img) and np.array_equal(big[3, 3], img[0, 0])


def test_text_lines_say_what_the_overlay_lists():
    text = "\n".join(text_lines(ROW, 10.0))
    for needle in ("frame 3", "t 0.30 s", "10.0 Hz", "L 0.50", "R 1.00", "visible yes", "coasting no",
                   "0.70 m", "0.72 m", "area 20 px", "true: 0.69 m"):
        assert needle in text


def test_video_round_trip(tmp_path):
    path = tmp_path / "run.mp4"
    n, fps = 25, 10
    with RunVideo(path, fps=fps) as video:
        for i in range(n):
            onboard = np.zeros((60, 80, 3), np.uint8)
            onboard[20:30, 2 * i:2 * i + 10] = (255, 255, 0)     # a ball moving right
            mask = np.zeros((60, 80), bool)
            mask[20:30, 2 * i:2 * i + 10] = True
            video.add(np.full((240, 320, 3), 90, np.uint8), onboard, mask, text_lines(dict(ROW, frame=i), fps))
    frames, got_fps = read_video(path)
    assert len(frames) == n == video.frames
    assert got_fps == pytest.approx(fps)
    expected = compose(np.zeros((240, 320, 3), np.uint8), np.zeros((60, 80, 3), np.uint8), None, [""])
    assert frames[0].shape == expected.shape
    onboard_panels = [f[:, 320:640].astype(int) for f in frames]
    assert np.abs(onboard_panels[0] - onboard_panels[10]).mean() > 5   # the onboard view changes
    assert np.abs(frames[0][:, :320].astype(int) - frames[10][:, :320]).mean() < 3  # the overhead does not
