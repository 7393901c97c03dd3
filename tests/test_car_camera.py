"""controller/car/camera.py: the recorded-run source, the OpenCV source, frame fitting, sensor mode choice."""
import sys
import time

import numpy as np
import pytest

from controller.car.camera import (
    PiCamera,
    RecordedRunSource,
    SourceEnded,
    UsbCamera,
    fit_frame,
    full_fov_mode,
    is_recorded_run,
    open_source,
)
from controller.car.config import CarParams
from controller.car.deps import MissingDependency
from controller.runlog import load_run


def test_recorded_run_plays_every_frame_with_its_logged_time(real_runs):
    run_dir = real_runs / "leftTurnKalman"
    run = load_run(run_dir)
    source = RecordedRunSource(run_dir)
    frames = [source.read() for _ in range(run.n_frames)]
    with pytest.raises(SourceEnded):
        source.read()
    assert np.array_equal(np.stack([f.rgb for f in frames]), run.camera)
    assert [f.t_s for f in frames] == [float(t) for t in run.log["t_s"]]
    assert str(source) == f"the recorded run {run.path} (fast pace)"  # what follower-car logs as its source


def test_recorded_pace_follows_the_logged_times(real_runs):
    source = RecordedRunSource(real_runs / "leftTurnKalman", pace="recorded")
    t_log, t_wall = [], []
    for _ in range(6):
        frame = source.read()
        t_log.append(frame.t_s)
        t_wall.append(time.monotonic())
    logged = np.array(t_log) - t_log[0]   # frames are due at these offsets from the first one,
    played = np.array(t_wall) - t_wall[0]  # on an absolute schedule (a late frame does not delay the rest)
    assert np.all(played >= logged - 0.005)
    late_s = played - logged  # only the scheduler makes a frame late: typically < 1 ms
    assert np.median(late_s) <= 0.05 and np.all(late_s <= 0.25)
    assert played[-1] > 0.3


def test_fast_pace_does_not_wait(real_runs):
    source = RecordedRunSource(real_runs / "leftTurnKalman")
    t0 = time.monotonic()
    for _ in range(load_run(real_runs / "leftTurnKalman").n_frames):
        source.read()
    assert time.monotonic() - t0 < 0.5  # the log spans 8.7 s


def test_a_folder_without_frames_or_a_bad_pace_is_refused(tmp_path, real_runs):
    (tmp_path / "telemetry.csv").write_text("t_s,visible,duty_left,duty_right\n0.0,0,0.0,0.0\n")
    with pytest.raises(ValueError, match="no frames.npz"):
        RecordedRunSource(tmp_path)
    with pytest.raises(ValueError, match="pace"):
        RecordedRunSource(real_runs / "leftTurnKalman", pace="slow")


def test_fit_frame_block_means_an_integer_downscale():
    big = np.zeros((120, 160, 3), np.uint8)
    big[0, 0], big[0, 1], big[1, 0], big[1, 1] = (10, 0, 0), (20, 0, 0), (30, 0, 0), (41, 0, 0)
    small = fit_frame(big, 80, 60)
    assert small.shape == (60, 80, 3) and small.dtype == np.uint8
    assert small[0, 0, 0] == 25  # (10 + 20 + 30 + 41) / 4 = 25.25
    assert fit_frame(small, 80, 60) is small


def test_fit_frame_resizes_any_other_size():
    pytest.importorskip("cv2")
    frame = np.full((48, 64, 3), (200, 100, 50), np.uint8)
    small = fit_frame(frame, 80, 60)
    assert small.shape == (60, 80, 3)
    assert np.array_equal(small[30, 40], [200, 100, 50])


def write_video(path, bgr, n_frames=5):
    cv2 = pytest.importorskip("cv2")
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (bgr.shape[1], bgr.shape[0]))
    assert writer.isOpened()
    for _ in range(n_frames):
        writer.write(bgr)
    writer.release()


def test_usb_camera_delivers_rgb_at_the_configured_size(tmp_path):
    # OpenCV's VideoCapture reads a file exactly as it reads a camera: BGR arrays.
    bgr = np.zeros((120, 160, 3), np.uint8)
    bgr[:, :80] = (0, 0, 255)    # red on the left half, in OpenCV's B, G, R order
    bgr[:, 80:] = (255, 0, 0)    # blue on the right half
    path = tmp_path / "cam.avi"
    write_video(path, bgr)
    camera = UsbCamera(device=str(path), width_px=80, height_px=60)
    try:
        frames = [camera.read() for _ in range(5)]
        with pytest.raises(RuntimeError, match="no frame"):
            camera.read()
    finally:
        camera.close()
    rgb = frames[0].rgb
    assert rgb.shape == (60, 80, 3) and rgb.dtype == np.uint8
    left, right = rgb[30, 10].astype(int), rgb[30, 70].astype(int)
    assert left[0] > 200 and left[2] < 60    # red is channel 0
    assert right[2] > 200 and right[0] < 60  # blue is channel 2
    times = [f.t_s for f in frames]
    assert times[0] == 0.0 and all(b >= a for a, b in zip(times, times[1:]))


def test_usb_camera_that_does_not_open_says_so():
    pytest.importorskip("cv2")
    with pytest.raises(RuntimeError, match="cannot open camera"):
        UsbCamera(device="/nonexistent/video.avi")


IMX219 = [  # picamera2's sensor_modes of a camera module v2 (size, fps, crop_limits)
    {"size": (640, 480), "fps": 103.33, "crop_limits": (1000, 752, 1280, 960), "bit_depth": 10},
    {"size": (1640, 1232), "fps": 41.85, "crop_limits": (0, 0, 3280, 2464), "bit_depth": 10},
    {"size": (1920, 1080), "fps": 47.57, "crop_limits": (680, 692, 1920, 1080), "bit_depth": 10},
    {"size": (3280, 2464), "fps": 21.19, "crop_limits": (0, 0, 3280, 2464), "bit_depth": 10},
]
OV5647 = [  # camera module v1
    {"size": (640, 480), "fps": 58.92, "crop_limits": (16, 0, 2560, 1920), "bit_depth": 10},
    {"size": (1296, 972), "fps": 46.34, "crop_limits": (0, 0, 2592, 1944), "bit_depth": 10},
    {"size": (1920, 1080), "fps": 32.81, "crop_limits": (348, 434, 1928, 1080), "bit_depth": 10},
    {"size": (2592, 1944), "fps": 15.63, "crop_limits": (0, 0, 2592, 1944), "bit_depth": 10},
]


def test_sensor_mode_keeps_the_whole_field_of_view_at_the_frame_rate():
    assert full_fov_mode(IMX219, 30.0)["size"] == (1640, 1232)  # its 640x480 is a crop
    assert full_fov_mode(OV5647, 30.0)["size"] == (640, 480)    # binned, 99 % of the width
    assert full_fov_mode(OV5647[1:], 50.0)["size"] == (1296, 972)
    assert full_fov_mode(IMX219, 200.0)["size"] == (1640, 1232)  # none is fast enough: widest, smallest


def test_pi_camera_without_picamera2_names_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "picamera2", None)
    with pytest.raises(MissingDependency, match="sudo apt install python3-picamera2"):
        PiCamera()


def test_open_source_reads_the_spec(real_runs, monkeypatch):
    assert is_recorded_run(str(real_runs / "leftTurnKalman"))
    assert not any(is_recorded_run(s) for s in ("picamera2", "usb", "usb:1"))
    assert isinstance(open_source(str(real_runs / "leftTurnKalman"), CarParams()), RecordedRunSource)
    with pytest.raises(ValueError, match="usb:N"):
        open_source("usb:x", CarParams())
    monkeypatch.setitem(sys.modules, "cv2", None)
    with pytest.raises(MissingDependency, match="python3-opencv"):
        open_source("usb:0", CarParams())
