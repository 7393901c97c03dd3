"""The camera's experiments on the twin: renders of the ball at known ranges and angles (Section III, Eq. 13-14).

The follower stands on the floor and the truck is put so that its ball sits at a chosen
range and azimuth from the onboard camera; ``twin.sim.onboard_camera.OnboardCamera`` renders the frame
as the Pi camera would deliver it (exposure, sensor noise), and the label is the true
camera-to-ball range and azimuth. The frames go through the same fit as a user's folder of
photographs (``calibration.fit.camera_fit``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from calibration.fit.camera_fit import CameraFit, fit_labelled, sight
from controller.params import PerceptionParams
from twin.sim.onboard_camera import CameraConfig, OnboardCamera
from twin.sim.physics import Pose2D, TwinPhysics
from twin.sim.world import WorldOptions

RANGES_M = (0.3, 0.45, 0.6, 0.8, 1.0, 1.25, 1.5)
"""The controller's working ranges: r_d of 0.30 (flown) and 0.45 m (paper) out to 1.5 m."""
ANGLES_DEG = (-24.0, -16.0, -8.0, 0.0, 8.0, 16.0)
"""Within the image's -29.2 to +20.3 deg (Eq. 13), the ball's 2 deg half-width inside the edges at 1 m."""
AREA_ANGLES_DEG = (-4.0, 0.0, 4.0)
"""Where the ball is put for its share of the image at 1 m (Section III)."""
STANDING = Pose2D(0.0, 0.0, 180.0)
"""The follower in the middle of the room, looking down its length."""

LabelledFrame = tuple[str, np.ndarray, float, float]


class BallRenders:
    """The twin's camera with the truck's ball moved about in front of it."""

    def __init__(self, ball: str, seed: int = 0) -> None:
        self.physics = TwinPhysics.from_world(WorldOptions(ball=ball))
        self.camera = OnboardCamera(self.physics.model.ptr, CameraConfig(), np.random.default_rng(seed))

    def frame(self, range_m: float, angle_deg: float) -> tuple[np.ndarray, float, float]:
        """(frame, true range m, true azimuth deg clockwise) with the ball ``range_m`` away at ``angle_deg``."""
        physics = self.physics
        physics.reset()
        physics.place_follower(STANDING)
        physics.place_ball(range_m, angle_deg)
        self.camera.reset()  # a new scene: the exposure settles on it, as on a car standing still
        frame = self.camera.capture(physics.data.ptr, dt_s=0.1)
        return (frame, *physics.true_range_angle())

    def labelled(self, ranges_m: Sequence[float] = RANGES_M,
                 angles_deg: Sequence[float] = ANGLES_DEG) -> list[LabelledFrame]:
        """A frame at every range and angle, named like a user's photographs."""
        frames = []
        for range_m in ranges_m:
            for angle_deg in angles_deg:
                frame, true_range_m, true_angle_deg = self.frame(range_m, angle_deg)
                frames.append((f"ball_{range_m:.2f}m_{angle_deg:+.0f}deg.png", frame, true_range_m, true_angle_deg))
        return frames

    def area_pct(self, perception: PerceptionParams, range_m: float = 1.0,
                 angles_deg: Sequence[float] = AREA_ANGLES_DEG) -> float:
        """Mean share of the image (A%, Eq. 12) the detected ball covers at ``range_m`` (NaN if never seen)."""
        areas = []
        for angle_deg in angles_deg:
            frame, true_range_m, true_angle_deg = self.frame(range_m, angle_deg)
            found = sight("", frame, true_range_m, true_angle_deg, perception)
            if found is not None:
                areas.append(found.area_pct)
        return float(np.mean(areas)) if areas else math.nan

    def __enter__(self) -> "BallRenders":
        return self

    def __exit__(self, *exc: object) -> None:
        self.camera.close()


@dataclass(frozen=True)
class TwinCamera:
    """Eq. 13-14 and the balls' share of the image at 1 m, as the twin's camera renders them."""

    fit: CameraFit
    yellow_area_pct_at_1m: float
    green_area_pct_at_1m: float


def measure_twin_camera(perception: PerceptionParams, seed: int = 0) -> TwinCamera:
    """Render both balls and fit Eq. 13-14 to the yellow one (the constants the car uses)."""
    as_yellow, as_green = (dataclasses.replace(perception, color=c) for c in ("yellow", "green"))
    with BallRenders("yellow", seed) as yellow:
        fit = fit_labelled(yellow.labelled(), as_yellow)
        yellow_area = yellow.area_pct(as_yellow)
    with BallRenders("green", seed) as green:
        green_area = green.area_pct(as_green)
    return TwinCamera(fit, yellow_area, green_area)
