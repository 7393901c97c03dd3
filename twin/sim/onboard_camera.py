"""The onboard camera: frames at the camera's rate, with jitter, auto-exposure and noise.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "twin/sim/onboard_camera.py".
"""
from __future__ import annotations

import math
import numbers
from typing import Callable, Optional, Sequence

import cv2
import mujoco
import numpy as np

from controller.lens import get_lens
from twin.sim.camera_config import MODEL_LENS, WINDOW_RGB, CameraConfig, ExposureConfig
from twin.sim.gl import NoGLBackend, require_rendering
from twin.sim.lens_render import LensRenderer, fit_offscreen, lens_plan
from twin.sim.physics import CAMERA, TwinPhysics, is_shared_model
from twin.sim.pose import Pose2D
from twin.sim.world import WorldOptions

FOLLOWER_GROUP = 2
"""Geom group of the follower's own visuals: not drawn by the onboard camera."""
_GAMMA = 2.2


class FrameClock:
    """Delivery times: intervals of 1/rate_hz plus Gaussian jitter, never shorter than half an interval.

    ``next_s`` gives the next frame's capture time and ``delivered_s`` its delivery time: the same, except with
    ``pair_lag_s`` (``CameraConfig.pair_lag_s``) every second frame is the second of a pair, captured that much
    before its delivery (never before the previous delivery).
    """

    def __init__(self, rate_hz: float, jitter_s: float, rng: np.random.Generator, pair_lag_s: float = 0.0) -> None:
        self.interval_s = 1.0 / rate_hz
        self.jitter_s = jitter_s
        self.rng = rng
        self.pair_lag_s = check_pair_lag_s(pair_lag_s)
        self.t_s = 0.0
        self.delivered_s = 0.0
        self._frames = 0

    def next_s(self) -> float:
        """The next capture time (the frame's delivery time is ``delivered_s`` then)."""
        step = self.interval_s + self.jitter_s * self.rng.standard_normal()
        previous_s = self.t_s
        self.t_s += max(step, 0.5 * self.interval_s)
        self.delivered_s = self.t_s
        self._frames += 1
        if self.pair_lag_s and self._frames % 2 == 0:
            return max(self.t_s - self.pair_lag_s, previous_s)
        return self.t_s


class LoggedClock:
    """Delivery times read from a recorded run: each logged time once, then none (``inf``).

    ``next_s`` gives the frame's capture time, ``delivered_s`` its logged time: the same, except for the second
    frame of a pair with ``pair_lag_s`` (``paired_capture_times``).
    """

    def __init__(self, times_s: Sequence[float], pair_lag_s: float = 0.0) -> None:
        times = np.asarray(times_s, dtype=float)
        if len(times) == 0 or not np.all(np.isfinite(times)) or times[0] < 0 or np.any(np.diff(times) <= 0):
            raise ValueError("frame times: must be finite, from 0 on and increasing")
        self._frames = iter(zip(paired_capture_times(times, pair_lag_s).tolist(), times.tolist()))
        self.delivered_s = 0.0

    def next_s(self) -> float:
        """The next frame's capture time (its logged time is ``delivered_s`` then); ``inf`` after the last."""
        capture_s, self.delivered_s = next(self._frames, (math.inf, math.inf))
        return capture_s


def check_pair_lag_s(pair_lag_s: float) -> float:
    """``pair_lag_s`` as a float; ``ValueError`` unless a finite number >= 0."""
    if isinstance(pair_lag_s, bool) or not isinstance(pair_lag_s, numbers.Real) or not 0.0 <= pair_lag_s < math.inf:
        raise ValueError(f"pair_lag_s: must be a number >= 0, got {pair_lag_s!r}")
    return float(pair_lag_s)


INTERVAL_TOLERANCE_S = 1e-9
"""Logged intervals this close to the median are the median (differences of times logged to 0.01 s differ from
one another in their last bits)."""


def paired_capture_times(logged_s: Sequence[float], pair_lag_s: float) -> np.ndarray:
    """When frames logged at ``logged_s`` were captured, by a camera that delivers them in pairs.

    A frame is the second of a pair when it follows an interval shorter than the run's median and the
    frame before it is not one itself; it was captured ``pair_lag_s`` before its log time would say
    (``CameraConfig.pair_lag_s``), the other frames at their log times. No capture goes before the
    previous one. With ``pair_lag_s`` 0 these are the logged times.
    """
    times = np.asarray(logged_s, dtype=float)
    if times.ndim != 1 or not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise ValueError("frame times: must be finite and never go back")
    pair_lag_s = check_pair_lag_s(pair_lag_s)
    capture = times.copy()
    if pair_lag_s == 0.0 or len(times) < 3:
        return capture
    intervals = np.diff(times)
    short = np.median(intervals) - INTERVAL_TOLERANCE_S
    second = False
    for i in range(1, len(times)):
        second = bool(intervals[i - 1] < short and not second)
        if second:
            capture[i] = max(times[i] - pair_lag_s, capture[i - 1])
    return capture


class AutoExposure:
    """A gain on radiance, steered so that the linear-light mean of the frames meets the target.

    Like the Pi camera's, it meters each delivered (clipped, 8-bit) frame and sets the
    exposure of the next one, so a saturated window pulls the rest of the image down once
    the frame meters above the target; below it the gain rises only up to ``max_gain``,
    where a dim scene stays dim and the ball keeps its brightness.
    """

    def __init__(self, config: ExposureConfig) -> None:
        self.config = config
        self.gain = 1.0
        self._target_linear = (config.target_mean / 255.0) ** _GAMMA
        self._linear = (np.arange(256) / 255.0) ** _GAMMA  # 8-bit level -> linear light

    def meter(self, frame: np.ndarray) -> float:
        """Mean linear light of an RGB uint8 frame."""
        gray = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
        return float(np.bincount(gray.ravel(), minlength=256) @ self._linear) / gray.size

    def _correction(self, frame: np.ndarray) -> float:
        return (self._target_linear / max(self.meter(frame), 1e-9)) ** (1.0 / _GAMMA)

    def settle(self, expose: Callable[[float], np.ndarray], iterations: int = 8) -> None:
        """Converge at once (the camera ran before the first frame); ``expose(gain)`` gives a frame."""
        for _ in range(iterations):
            self._set(self.gain * self._correction(expose(self.gain)))

    def update(self, frame: np.ndarray, dt_s: float) -> None:
        """After delivering ``frame``, move the gain towards the target
        by the share of ``dt_s`` in the time constant."""
        fraction = 1.0 - math.exp(-dt_s / self.config.timeconst_s)
        self._set(self.gain * self._correction(frame) ** fraction)

    def _set(self, gain: float) -> None:
        self.gain = min(max(gain, self.config.min_gain), self.config.max_gain)


class NoiseSource:
    """Gaussian sensor noise, drawn from a long seeded table at a random offset per frame.

    Drawing 14 400 normals per frame costs more than rendering it; a table of 2^20
    values read from a fresh random offset each frame is as independent frame to frame
    for the controller's purposes, and just as reproducible.
    """

    TABLE_SIZE = 1 << 20

    def __init__(self, sigma: float, rng: np.random.Generator) -> None:
        self.rng = rng
        self.table = (sigma * rng.standard_normal(self.TABLE_SIZE)).astype(np.float32)

    def next(self, n: int) -> np.ndarray:
        start = int(self.rng.integers(0, self.TABLE_SIZE - n))
        return self.table[start:start + n]


def make_renderer(model: mujoco.MjModel, height_px: int, width_px: int) -> mujoco.Renderer:
    """An offscreen renderer, or ``NoGLBackend`` saying which packages to install."""
    require_rendering()
    try:
        return mujoco.Renderer(model, height_px, width_px)
    except Exception as err:  # the GL stack reports failures with many exception types
        raise NoGLBackend(f"offscreen rendering failed ({type(err).__name__}: {err}). "
                          "Try MUJOCO_GL=egl or MUJOCO_GL=osmesa; on Debian/Ubuntu install "
                          "libegl1 libgl1 libegl-mesa0 (EGL) or libosmesa6 (OSMesa).") from err


RENDERER_POOL_SIZE = 4
"""Idle offscreen renderers kept for later cameras in this process (each holds a GL context)."""
_idle_renderers: list[tuple[mujoco.MjModel, int, int, mujoco.Renderer]] = []


def take_renderer(model: mujoco.MjModel, height_px: int, width_px: int) -> mujoco.Renderer:
    """An idle renderer of this very model and size (``give_back_renderer``), else a new one."""
    for i, (owner, height, width, renderer) in enumerate(_idle_renderers):
        if owner is model and (height, width) == (height_px, width_px):
            return _idle_renderers.pop(i)[3]
    return make_renderer(model, height_px, width_px)


def give_back_renderer(model: mujoco.MjModel, renderer: mujoco.Renderer) -> None:
    """Keep ``renderer`` for the next camera on ``model`` when later runs share that model (a cached
    world's, ``twin.sim.physics.is_shared_model``), else close it: a look's own model dies with its run.
    Idle renderers of worlds dropped from the cache are closed too, and the longest idle one beyond
    ``RENDERER_POOL_SIZE``."""
    for entry in [entry for entry in _idle_renderers if not is_shared_model(entry[0])]:
        _idle_renderers.remove(entry)
        entry[3].close()
    if not is_shared_model(model):
        renderer.close()
        return
    _idle_renderers.append((model, renderer.height, renderer.width, renderer))
    while len(_idle_renderers) > RENDERER_POOL_SIZE:
        _idle_renderers.pop(0)[3].close()


class OnboardCamera:
    """Renders ``follower/onboard`` frames as the Pi camera would deliver them.

    >>> from twin.sim.physics import TwinPhysics
    >>> physics = TwinPhysics.from_world()
    >>> camera = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    >>> camera.capture(physics.data.ptr, dt_s=0.1).shape
    (60, 80, 3)
    """

    def __init__(self, model: mujoco.MjModel, config: CameraConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.exposure = AutoExposure(config.exposure)
        ss = config.supersample
        self._model = model
        self._lens: Optional[LensRenderer] = None
        if config.lens == MODEL_LENS:
            self._renderer = take_renderer(model, config.height_px * ss, config.width_px * ss)
        else:
            plan = lens_plan(get_lens(config.lens), config.width_px * ss, config.height_px * ss)
            fit_offscreen(model, plan)
            self._renderer = take_renderer(model, plan.atlas_height_px, plan.atlas_width_px)
            self._lens = LensRenderer(self._renderer, plan)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[FOLLOWER_GROUP] = 0
        self._pixels = np.empty((config.height_px * ss, config.width_px * ss, 3), np.uint8)
        self._noise = NoiseSource(config.noise_levels, rng)
        self._settled = False

    def radiance(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W, 3) float32 radiance in 8-bit render levels; the window's pixels at its radiance."""
        if self._lens is None:
            self._renderer.update_scene(data, camera=self._camera, scene_option=self._option)
            self._renderer.render(out=self._pixels)
            window = cv2.inRange(self._pixels, WINDOW_RGB, WINDOW_RGB)
            pixels = self._pixels
        else:
            pixels, window = self._lens.render(data, self._camera, self._option)
        if self.config.supersample > 1:  # the sensor bins its pixels: block means
            size = (self.config.width_px, self.config.height_px)
            pixels = cv2.resize(pixels, size, interpolation=cv2.INTER_AREA)
            window = cv2.resize(window, size, interpolation=cv2.INTER_AREA)
        radiance = pixels.astype(np.float32)
        if window.any():  # window (0-255 = share of the pixel) x (radiance - 1) more render levels
            extra = np.float32(self.config.exposure.window_radiance - 1.0)
            radiance += (window.astype(np.float32) * extra)[:, :, None]
        return radiance

    def _expose(self, radiance: np.ndarray, gain: float, noise: bool) -> np.ndarray:
        levels = radiance * np.float32(gain)
        if noise:
            levels += self._noise.next(levels.size).reshape(levels.shape)
        return np.clip(levels + np.float32(0.5), 0, 255).astype(np.uint8)

    def capture(self, data: mujoco.MjData, dt_s: float) -> np.ndarray:
        """One (H, W, 3) uint8 RGB frame; ``dt_s`` is the time since the previous one."""
        radiance = self.radiance(data)
        if not self._settled:
            self.exposure.settle(lambda gain: self._expose(radiance, gain, noise=False))
            self._settled = True
        frame = self._expose(radiance, self.exposure.gain, noise=True)
        self.exposure.update(frame, dt_s)  # sets the exposure of the next frame
        return frame

    def reset(self) -> None:
        """Forget the exposure: the next frame settles it afresh (after teleporting the car)."""
        self._settled = False

    def close(self) -> None:
        """Hand the renderer back for the next camera on the same model (``give_back_renderer``)."""
        give_back_renderer(self._model, self._renderer)


def render_onboard(follower_pose: Pose2D, leader_pose: Pose2D, *, camera: CameraConfig = CameraConfig(),
                   world: Optional[WorldOptions] = None, sheet_raised: bool = False, seed: int = 0) -> np.ndarray:
    """One onboard frame, (height, width, 3) uint8 (60x80 by default, Section V), of the cars at these poses.

    The exposure settles on the scene first, as on a car standing still; ``seed`` draws the sensor noise.
    """
    physics = TwinPhysics.from_world(world or WorldOptions())
    physics.reset()
    physics.place_follower(follower_pose)
    physics.place_leader(leader_pose)
    physics.hold_sheet(sheet_raised)
    physics.sync_kinematics()
    onboard = OnboardCamera(physics.model.ptr, camera, np.random.default_rng(seed))
    try:
        return onboard.capture(physics.data.ptr, dt_s=1.0 / camera.rate_hz)
    finally:
        onboard.close()
