"""How the room looks to the camera: light level and colour, the ball's hue and brightness.

Domain randomisation of what the camera sees (Section V: the threshold of Eq. 10 meets a
room whose light changes with the weather and the lamps). ``LookConfig`` is data (a sweep
spec's ``scene.*`` axes, ``twin run --set scene.KEY=VALUE``); ``apply_look`` writes it into a
compiled model before the first frame: the room's lights and the headlight are scaled by
``light_level`` and tinted by the red and blue gains (a white balance), the ball's material
turned by ``ball_hue_shift_deg`` in hue and scaled by ``ball_brightness`` in value. The
window's brightness is the camera's (``exposure.window_radiance``), the grip the tyres'
(``twin.tyre_friction``).
"""
from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

ROOM_LIGHTS = ("ceiling", "daylight")
BALL_MATERIALS = ("truck/ball_yellow", "truck/ball_green")


@dataclass(frozen=True)
class LookConfig:
    """Changes to the room's appearance; the defaults leave the model as it is."""

    light_level: float = 1.0
    """Factor on every light's ambient and diffuse intensity."""
    light_red_gain: float = 1.0
    """Factor on the red channel of the lights (warm light > 1)."""
    light_blue_gain: float = 1.0
    """Factor on the blue channel of the lights (daylight > 1)."""
    ball_hue_shift_deg: float = 0.0
    """Turn of the ball's hue (HSV)."""
    ball_brightness: float = 1.0
    """Factor on the ball's HSV value, clipped to 1."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"scene.{f.name}: expected a finite number, got {value!r}")
            if f.name != "ball_hue_shift_deg" and value < 0:
                raise ValueError(f"scene.{f.name}: must be >= 0, got {value!r}")

    @property
    def active(self) -> bool:
        return self != LookConfig()


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: tuple[str, ...]) -> list[int]:
    return [i for i in (mujoco.mj_name2id(model, kind, n) for n in names) if i >= 0]


def apply_look(model: mujoco.MjModel, look: LookConfig) -> None:
    """Write ``look`` into the compiled ``model`` (lights, headlight, ball materials)."""
    tint = np.array([look.light_red_gain, 1.0, look.light_blue_gain], dtype=np.float32) * look.light_level
    for light in _ids(model, mujoco.mjtObj.mjOBJ_LIGHT, ROOM_LIGHTS):
        model.light_diffuse[light] *= tint
        model.light_ambient[light] *= tint
    model.vis.headlight.ambient[:] = np.asarray(model.vis.headlight.ambient) * tint
    model.vis.headlight.diffuse[:] = np.asarray(model.vis.headlight.diffuse) * tint
    for material in _ids(model, mujoco.mjtObj.mjOBJ_MATERIAL, BALL_MATERIALS):
        h, s, v = colorsys.rgb_to_hsv(*model.mat_rgba[material, :3])
        h = (h + look.ball_hue_shift_deg / 360.0) % 1.0
        model.mat_rgba[material, :3] = colorsys.hsv_to_rgb(h, s, min(v * look.ball_brightness, 1.0))
