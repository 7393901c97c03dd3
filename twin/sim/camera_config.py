"""The onboard camera's settings: frame timing, image formation and the automatic exposure.

Plain data (no MuJoCo), so that ``twin --help`` can state their defaults; ``twin.sim.onboard_camera`` renders
with them.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

from controller.frame_size import FRAME_HEIGHT_PX, FRAME_WIDTH_PX
from controller.lens import PINHOLE_2019, get_lens
from controller.runlog import MAX_FRAME_SIDE_PX  # a run folder holds no larger frame

MODEL_LENS = PINHOLE_2019.name
"""The lens of the model's camera ``follower/onboard``, which MuJoCo draws directly; any other lens is drawn
from pinhole views resampled through it (``twin.sim.lens_render``)."""
PAIR_LAG_2019_S = 0.05
"""The 2019 car's pair lag (``CameraConfig.pair_lag_s``), fitted open loop to its frames' single-frame shifts
(0.03-0.05 s; ``twin replay-duties --pair-lag``). Not the default: in closed loop it worsens leftTurnKalman's
re-enactment after the blind span (docs/fidelity.md, "The camera's frame timing")."""
WINDOW_RGB = (255, 255, 255)
"""The emissive window renders pure white whatever else the render holds: the camera finds it by this colour."""


def check_numbers(instance: object, section: str, names: tuple[str, ...], integers: tuple[str, ...] = ()) -> None:
    """A one-line ``ValueError`` naming ``section.NAME`` for a field of ``names`` that is not a real number (or of
    ``integers`` not an integer), before the bounds compare it."""
    for name in names + integers:
        value = getattr(instance, name)
        kind_type = numbers.Integral if name in integers else numbers.Real  # numpy's scalars too
        if isinstance(value, bool) or not isinstance(value, kind_type):
            kind = "an integer" if name in integers else "a number"
            raise ValueError(f"{section}.{name}: expected {kind}, got {str(value)[:40]!r}")


@dataclass(frozen=True)
class ExposureConfig:
    """The camera's automatic exposure (Section V, Dynamic Lighting)."""

    target_mean: float = 140.0
    """The metered light (a frame's linear-light mean, as an 8-bit level) the exposure holds when it can.
    The recorded ball dimmed only in frames metering above about this (a knee at 135-140 fits the runs'
    frames best: 7.5 levels rms of ball green, 8.2 with none)."""
    timeconst_s: float = 0.3
    """How fast the exposure follows a change of scene brightness."""
    window_radiance: float = 12.0
    """The window's radiance relative to a full-scale room render (Section V: > 10x the room)."""
    min_gain: float = 0.1
    """The shortest exposure, as a gain on a full-scale room render."""
    max_gain: float = 1.08
    """The longest exposure (the shutter at the frame period times the largest analog gain), as a gain
    on a full-scale room render: the recorded runs' room metered below the target at it, so the
    exposure stayed there. Fitted on the twin's closed loop: 1.08 puts the ball's median green at 160 in
    every scenario (the real ball: 145-175) and the frame means at 88-108 (real 88-118)."""

    def __post_init__(self) -> None:
        check_numbers(self, "exposure", ("target_mean", "timeconst_s", "window_radiance", "min_gain", "max_gain"))
        if not 0.0 < self.min_gain <= self.max_gain < math.inf:
            raise ValueError(f"exposure.min_gain, exposure.max_gain: need 0 < min_gain <= max_gain, "
                             f"got {self.min_gain!r} and {self.max_gain!r}")
        if not 0.0 < self.target_mean < 255.0:
            raise ValueError(f"exposure.target_mean: must be in (0, 255), got {self.target_mean!r}")
        if not 0.0 < self.timeconst_s < math.inf:
            raise ValueError(f"exposure.timeconst_s: must be > 0, got {self.timeconst_s!r}")
        if not 1.0 <= self.window_radiance < math.inf:
            raise ValueError(f"exposure.window_radiance: must be >= 1, got {self.window_radiance!r}")


@dataclass(frozen=True)
class CameraConfig:
    """Frame timing and image formation of the onboard camera."""

    rate_hz: float = 10.0
    """Mean frame rate (Section V: 5-15 Hz; the recorded runs: 10.8 and 12.2 Hz)."""
    jitter_s: float = 0.02
    """Standard deviation of the frame interval (the recorded runs: 0.020 and 0.021 s)."""
    latency_s: float = 0.1
    """Delivery-to-motors latency: the duties of a frame reach the motors this much after the controller got
    it (its logged time). Capture-to-command for every frame but the second of a pair, whose capture is
    ``pair_lag_s`` more before its command."""
    pair_lag_s: float = 0.0
    """Frames delivered in pairs: the second frame of a pair is this much older at its delivery (logged) time
    than the first; the controller's clock (its dt, the telemetry's ``t_s``) and the command keep the delivery
    time (``twin.run``). Logged times (``onboard_camera.paired_capture_times``): the frame after a shorter than
    median interval; the camera's clock (``FrameClock``): every second frame. 0: every frame's age is the same.
    The 2019 car's frames fit 0.03-0.05 s open loop (``twin replay-duties``): their single-frame shifts alternate
    small / large, about 2 / 15 px in a pivot, while their logged intervals alternate 0.08 / 0.12 s."""
    width_px: int = FRAME_WIDTH_PX
    height_px: int = FRAME_HEIGHT_PX
    lens: str = MODEL_LENS
    """The lens: a preset of ``controller.lens.LENSES`` (``pinhole50``, ``fisheye120``, ``fisheye160``) or a
    lens file ``NAME.toml`` with a ``[lens]`` table (``twin lens-fit`` writes one)."""
    supersample: int = 1
    """Render this many times larger and average blocks, as the sensor bins its pixels (2 costs
    about 0.3 ms more per frame; the frame statistics barely change)."""
    noise_levels: float = 1.5
    """Standard deviation of the sensor noise, in 8-bit levels."""
    exposure: ExposureConfig = field(default_factory=ExposureConfig)

    def __post_init__(self) -> None:
        check_numbers(self, "camera", ("rate_hz", "jitter_s", "latency_s", "pair_lag_s", "noise_levels"),
                      ("width_px", "height_px", "supersample"))
        if not 1.0 <= self.rate_hz <= 30.0:
            raise ValueError(f"rate_hz: must be in [1, 30], got {self.rate_hz!r}")
        if not 0.0 <= self.jitter_s < 1.0 / self.rate_hz:
            raise ValueError(f"jitter_s: must be in [0, one frame interval), got {self.jitter_s!r}")
        if self.latency_s < 0.0:
            raise ValueError(f"latency_s: must be >= 0, got {self.latency_s!r}")
        if not 0.0 <= self.pair_lag_s < 1.0 / self.rate_hz:
            raise ValueError(f"pair_lag_s: must be in [0, one frame interval), got {self.pair_lag_s!r}")
        if self.supersample < 1 or self.width_px < 1 or self.height_px < 1:
            raise ValueError("width_px, height_px and supersample must be >= 1")
        if max(self.width_px, self.height_px) * self.supersample > MAX_FRAME_SIDE_PX:
            raise ValueError(f"width_px, height_px: at most {MAX_FRAME_SIDE_PX} px each, supersample included, got "
                             f"{self.width_px}x{self.height_px} x {self.supersample}")
        try:
            get_lens(self.lens).check_frame(self.width_px, self.height_px)
        except ValueError as err:
            raise ValueError(f"camera.lens: {err}") from None
