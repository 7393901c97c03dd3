"""Frame sources: the Pi camera (picamera2), a USB camera (OpenCV) and a recorded run.

Every source has ``read() -> Frame`` (blocks until the next frame; an RGB uint8 array and
its capture time ``t_s``) and ``close()``. Live cameras deliver ``CarParams``' frame size
(80x60, report Section V) and times in seconds since their first frame; a recorded run
delivers its frames and its logged ``t_s`` unchanged and raises ``SourceEnded`` after the
last one.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, NamedTuple, Optional, Protocol, Sequence

import numpy as np

from controller.car.config import CarParams
from controller.car.deps import require
from controller.runlog import load_run

_CAR = CarParams()
"""The device defaults: ``CarParams``' (the 2019 car's)."""
PACES = ("fast", "recorded")
"""How a recorded run plays: as fast as the loop takes frames, or at the logged times."""


class Frame(NamedTuple):
    """One camera frame."""

    rgb: np.ndarray
    """(H, W, 3) uint8, R, G, B."""
    t_s: float
    """Capture time, s."""


class SourceEnded(Exception):
    """A recorded run has no more frames."""


class FrameSource(Protocol):
    def read(self) -> Frame: ...

    def close(self) -> None: ...


def fit_frame(rgb: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """``rgb`` at ``width_px`` x ``height_px``: block means for integer factors, else OpenCV's INTER_AREA."""
    height, width = rgb.shape[:2]
    if (width, height) == (width_px, height_px):
        return rgb
    if width % width_px == 0 and height % height_px == 0:
        fy, fx = height // height_px, width // width_px
        blocks = rgb.reshape(height_px, fy, width_px, fx, 3).mean(axis=(1, 3))
        return np.rint(blocks).astype(np.uint8)
    cv2 = require("cv2")
    return cv2.resize(rgb, (width_px, height_px), interpolation=cv2.INTER_AREA)


FULL_FOV_FRACTION = 0.95
"""A sensor mode whose crop is at least this fraction of the widest one counts as full field of view."""


def full_fov_mode(modes: Sequence[dict[str, Any]], rate_hz: float) -> dict[str, Any]:
    """The smallest sensor mode that sees the whole field of view at ``rate_hz`` or faster.

    Small modes of some sensors are crops (the IMX219's 640x480 is), which would shrink
    the 50 degree field of view that Eq. 13's angle calibration assumes (Section III).
    ``modes`` are picamera2's ``sensor_modes`` (``size``, ``fps``, ``crop_limits``).
    """
    fast = [m for m in modes if m["fps"] >= rate_hz] or list(modes)
    widest = max(m["crop_limits"][2] for m in fast)
    full = [m for m in fast if m["crop_limits"][2] >= FULL_FOV_FRACTION * widest]
    return min(full, key=lambda m: m["size"][0] * m["size"][1])


class _Clock:
    """Times relative to the first frame."""

    def __init__(self) -> None:
        self._t0: Optional[float] = None

    def since_first(self, t: float) -> float:
        if self._t0 is None:
            self._t0 = t
        return t - self._t0


class PiCamera:
    """The Pi camera through picamera2 (report Section III: the car's only sensor).

    Frames come in picamera2's ``"BGR888"`` format, whose arrays are in R, G, B order
    (its ``"RGB888"`` arrays are B, G, R). The sensor runs at a fixed ``rate_hz``
    (FrameDurationLimits min = max) in the smallest full-field-of-view mode, with
    ``queue=False`` so that every ``read`` waits for a fresh frame rather than an old one.
    ``t_s`` comes from libcamera's SensorTimestamp. Needs picamera2 >= 0.3.17 (the
    ``sensor`` configuration); listing the sensor modes takes a few seconds on a Pi Zero.
    Not tested here: there is no camera on the test machine.
    """

    def __init__(self, *, width_px: int = _CAR.camera_width_px, height_px: int = _CAR.camera_height_px,
                 rate_hz: float = _CAR.camera_rate_hz, camera_num: int = 0) -> None:
        picamera2 = require("picamera2")
        self.width_px, self.height_px = width_px, height_px
        self._camera = picamera2.Picamera2(camera_num)
        try:
            mode = full_fov_mode(self._camera.sensor_modes, rate_hz)
            period_us = round(1e6 / rate_hz)
            self._camera.configure(self._camera.create_video_configuration(
                main={"size": (width_px, height_px), "format": "BGR888"},
                sensor={"output_size": mode["size"], "bit_depth": mode["bit_depth"]},
                controls={"FrameDurationLimits": (period_us, period_us)},
                queue=False,
            ))
            self._camera.start()
        except BaseException:
            self._camera.close()
            raise
        self._clock = _Clock()

    def read(self) -> Frame:
        request = self._camera.capture_request()
        try:
            rgb = request.make_array("main")
            t_ns = request.get_metadata()["SensorTimestamp"]
        finally:
            request.release()
        return Frame(fit_frame(rgb, self.width_px, self.height_px), self._clock.since_first(t_ns) * 1e-9)

    def close(self) -> None:
        self._camera.close()


class UsbCamera:
    """A USB (UVC) camera, or anything else OpenCV's ``VideoCapture`` opens.

    OpenCV delivers B, G, R; frames are converted to R, G, B and fitted to the
    configured size. ``t_s`` is the monotonic time at which ``read`` got the frame
    (OpenCV has no reliable capture timestamp for cameras); the driver buffer is
    set to one frame so that the frame is fresh.
    """

    def __init__(self, *, device: int | str = 0, width_px: int = _CAR.camera_width_px,
                 height_px: int = _CAR.camera_height_px, rate_hz: float = _CAR.camera_rate_hz) -> None:
        self._cv2 = cv2 = require("cv2")
        self.width_px, self.height_px = width_px, height_px
        self.device = device
        self._capture = cv2.VideoCapture(device)
        if not self._capture.isOpened():
            raise RuntimeError(f"cannot open camera {device!r} with OpenCV")
        self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, width_px)
        self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height_px)
        self._capture.set(cv2.CAP_PROP_FPS, rate_hz)
        self._capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        self._clock = _Clock()

    def read(self) -> Frame:
        ok, bgr = self._capture.read()
        t_s = self._clock.since_first(time.monotonic())
        if not ok:
            raise RuntimeError(f"camera {self.device!r} delivered no frame (unplugged?)")
        rgb = self._cv2.cvtColor(bgr, self._cv2.COLOR_BGR2RGB)
        return Frame(fit_frame(rgb, self.width_px, self.height_px), t_s)

    def close(self) -> None:
        self._capture.release()


class RecordedRunSource:
    """The frames of a run folder (``frames.npz`` + ``telemetry.csv``) with their logged ``t_s``.

    ``pace="fast"`` hands out the next frame at once; ``"recorded"`` waits until the
    logged time since the first frame has passed on the monotonic clock.
    """

    def __init__(self, run_dir: str | Path, *, pace: str = "fast") -> None:
        if pace not in PACES:
            raise ValueError(f"pace must be one of {list(PACES)}, got {pace!r}")
        run = load_run(run_dir)
        if run.camera is None:
            raise ValueError(f"{run.path}: no frames.npz to play")
        self.run = run
        self.pace = pace
        self._t_s = run.log["t_s"].astype(float)
        self._next = 0
        self._start: Optional[float] = None


    def __str__(self) -> str:
        return f"the recorded run {self.run.path} ({self.pace} pace)"
    def read(self) -> Frame:
        i = self._next
        if i >= len(self._t_s):
            raise SourceEnded(f"{self.run.path}: all {len(self._t_s)} frames played")
        if self.pace == "recorded":
            if self._start is None:
                self._start = time.monotonic()
            delay_s = self._start + (self._t_s[i] - self._t_s[0]) - time.monotonic()
            if delay_s > 0:
                time.sleep(delay_s)
        self._next = i + 1
        return Frame(self.run.camera[i], float(self._t_s[i]))

    def close(self) -> None:
        """Nothing to release."""


def is_recorded_run(spec: str) -> bool:
    """Whether a ``--source`` names a recorded run folder rather than a camera."""
    return spec != "picamera2" and spec != "usb" and not spec.startswith("usb:")


def open_source(spec: str, car: CarParams, *, pace: str = "fast") -> FrameSource:
    """``picamera2``, ``usb`` / ``usb:N`` (OpenCV device N) or the path of a recorded run folder."""
    if is_recorded_run(spec):
        return RecordedRunSource(spec, pace=pace)
    size = {"width_px": car.camera_width_px, "height_px": car.camera_height_px, "rate_hz": car.camera_rate_hz}
    if spec == "picamera2":
        return PiCamera(**size)
    index = spec.partition(":")[2] or "0"
    if not index.isdigit():
        raise ValueError(f"--source {spec!r}: expected usb or usb:N with N a device number")
    return UsbCamera(device=int(index), **size)
