"""Any lens from MuJoCo: pinhole views around the onboard camera, resampled through the lens.

MuJoCo's classic OpenGL renderer draws pinhole images only (it ignores a camera's ``projection="fisheye"``).
So a lens image is made the way a panorama is: a few pinhole views from the camera's place (the faces of a
cube around it, or three views turned left, ahead and right), of which only the parts the lens sees are
drawn, side by side in one atlas; then one ``cv2.remap`` takes each output pixel from the view its ray falls
in (``controller.lens.Lens.unproject``). The maps are computed once per lens and image size (``lens_plan``),
which takes the layout that costs least to draw. A view's pixel is at most half an output pixel wide at the
image centre (``VIEW_DENSITY``).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Optional

import cv2
import mujoco
import numpy as np

from controller.lens import Lens, pixel_centres
from twin.sim.camera_config import WINDOW_RGB

VIEW_DENSITY = 2.0
"""View pixels per output pixel at the image centre (the views' focal length over the lens's)."""
BORDER_PX = 2
"""View pixels drawn beyond the outermost ray a view serves, so that bilinear sampling stays on the view."""
NEAR_M = 0.01
"""The views' near clipping plane: a view straight down must still see the floor 0.1 m below the camera."""
MAX_OFF_AXIS_DEG = 75.0
"""No view serves a ray further than this from its axis (a pinhole view's size grows as the tangent)."""
VIEW_COST_PX = 12000
"""What one more view costs to draw, in view pixels: in Mesa's software rasteriser a view of the room's 60
geoms costs 0.24-0.34 ms before its pixels, 1000 view pixels 0.024 ms (a fit to twelve plans, this machine)."""

_CUBE: dict[str, tuple[tuple[int, int, int], tuple[int, int, int]]] = {
    "front": ((0, 0, 1), (0, -1, 0)),
    "right": ((1, 0, 0), (0, -1, 0)),
    "left": ((-1, 0, 0), (0, -1, 0)),
    "up": ((0, -1, 0), (0, 0, -1)),
    "down": ((0, 1, 0), (0, 0, 1)),
    "back": ((0, 0, -1), (0, -1, 0)),
}
"""The cube's faces: (forward, up) in the camera's frame (x right, y down, z forward); a face's right is
forward x up, as in OpenGL."""
TURNS_DEG = (45, 50, 55, 60)
"""The turns of the three-view layouts: views turned this far left and right of the one ahead."""


def _basis(forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(3, 3): a view's right, down and forward, as rows, in the camera's frame."""
    return np.stack([np.cross(forward, up), -up, forward])


def _turned(turn_deg: float) -> np.ndarray:
    """The basis of a view turned ``turn_deg`` to the right about the camera's vertical."""
    turn = math.radians(turn_deg)
    return _basis(np.array([math.sin(turn), 0.0, math.cos(turn)]), np.array([0.0, -1.0, 0.0]))


LAYOUTS: dict[str, tuple[tuple[str, np.ndarray], ...]] = {
    "cube": tuple((face, _basis(np.array(f, float), np.array(u, float))) for face, (f, u) in _CUBE.items()),
    **{f"turned{turn}": (("left", _turned(-turn)), ("front", _turned(0.0)), ("right", _turned(turn)))
       for turn in TURNS_DEG},
}
"""The ways of covering the sphere of rays with pinhole views: named views and their bases."""


@dataclass(frozen=True)
class LensView:
    """The part of one pinhole view that the lens sees, drawn into the atlas."""

    name: str
    basis: tuple[tuple[float, float, float], ...]
    """The view's right, down and forward in the camera's frame (x right, y down, z forward)."""
    left: float
    """Tangent of the view's left edge (along its right), at unit distance."""
    top: float
    """Tangent of the view's top edge (along its down)."""
    width_px: int
    height_px: int
    x_px: int
    """The view's first column in the atlas."""


@dataclass(frozen=True)
class LensPlan:
    """The views to draw and the remap maps from the atlas into the lens image."""

    layout: str
    views: tuple[LensView, ...]
    focal_px: float
    """The views' focal length: view pixels per unit tangent."""
    atlas_width_px: int
    atlas_height_px: int
    map1: np.ndarray
    map2: np.ndarray
    """``cv2.remap``'s fixed-point maps (``cv2.convertMaps``), rows counted from the atlas's bottom (OpenGL's)."""

    @property
    def cost_px(self) -> int:
        """What the plan costs to draw, in view pixels (``VIEW_COST_PX``)."""
        return sum(view.width_px * view.height_px for view in self.views) + VIEW_COST_PX * len(self.views)


def _plan(layout: str, rays: np.ndarray, focal_px: float, shape: tuple[int, int]) -> Optional[LensPlan]:
    """The plan of one layout for these rays (one per output pixel); None when a ray is too far off every view."""
    bases = LAYOUTS[layout]
    along = rays @ np.stack([basis[2] for _, basis in bases]).T
    view_of = np.argmax(along, axis=1)
    if along[np.arange(len(rays)), view_of].min() < math.cos(math.radians(MAX_OFF_AXIS_DEG)):
        return None
    map_x = np.empty(len(rays), np.float32)
    map_y = np.empty(len(rays), np.float32)
    views, x_px, margin = [], 0, BORDER_PX / focal_px
    for i, (name, basis) in enumerate(bases):
        mine = view_of == i
        if not mine.any():
            continue
        local = rays[mine] @ basis.T
        a, b = local[:, 0] / local[:, 2], local[:, 1] / local[:, 2]
        left, top = float(a.min()) - margin, float(b.min()) - margin
        width = math.ceil((float(a.max()) + margin - left) * focal_px)
        height = math.ceil((float(b.max()) + margin - top) * focal_px)
        views.append(LensView(name, tuple(map(tuple, basis.tolist())), left, top, width, height, x_px))
        map_x[mine] = x_px + (a - left) * focal_px - 0.5
        map_y[mine] = (b - top) * focal_px - 0.5
        x_px += width
    atlas_height = max(view.height_px for view in views)
    map_y = atlas_height - 1 - map_y  # OpenGL's rows count from the bottom; the views sit at the atlas's top
    map1, map2 = cv2.convertMaps(map_x.reshape(shape), map_y.reshape(shape), cv2.CV_16SC2)
    return LensPlan(layout, tuple(views), focal_px, x_px, atlas_height, map1, map2)


@functools.lru_cache(maxsize=16)
def lens_plan(lens: Lens, width_px: int, height_px: int, layout: Optional[str] = None) -> LensPlan:
    """The views and maps for ``lens`` at ``width_px`` x ``height_px``: of ``layout``, else of the cheapest."""
    if layout is not None and layout not in LAYOUTS:
        raise ValueError(f"layout {layout!r}: expected one of {sorted(LAYOUTS)}")
    rays = lens.unproject(pixel_centres(width_px, height_px), width_px, height_px)
    focal_px = VIEW_DENSITY * lens.focal_per_width * width_px
    plans = [_plan(name, rays, focal_px, (height_px, width_px)) for name in ([layout] if layout else LAYOUTS)]
    plans = [plan for plan in plans if plan is not None]
    if not plans:
        raise ValueError(f"layout {layout}: some of the lens's rays are more than {MAX_OFF_AXIS_DEG:g} deg off "
                         "every view")
    return min(plans, key=lambda plan: plan.cost_px)


def fit_offscreen(model: mujoco.MjModel, plan: LensPlan) -> None:
    """Enlarge ``model``'s offscreen buffer (``visual/global``) to hold the plan's atlas, for renderers made later."""
    visual = model.vis.global_
    visual.offwidth = max(visual.offwidth, plan.atlas_width_px)
    visual.offheight = max(visual.offheight, plan.atlas_height_px)


class LensRenderer:
    """Renders the onboard camera's view through a lens: the plan's views into one atlas, then one remap.

    ``renderer`` is an offscreen renderer of the atlas's size (``fit_offscreen`` makes room for it). ``render``
    gives the lens image and the share (0-255) of each pixel that is the emissive window, which renders pure
    white (``OnboardCamera.radiance`` turns it into the window's radiance).
    """

    def __init__(self, renderer: mujoco.Renderer, plan: LensPlan) -> None:
        if (renderer.height, renderer.width) != (plan.atlas_height_px, plan.atlas_width_px):
            raise ValueError(f"renderer: need {plan.atlas_width_px}x{plan.atlas_height_px} px for the atlas, "
                             f"got {renderer.width}x{renderer.height}")
        self.plan = plan
        self._renderer = renderer
        self._atlas = np.empty((plan.atlas_height_px, plan.atlas_width_px, 3), np.uint8)
        self._rects = [mujoco.MjrRect(view.x_px, plan.atlas_height_px - view.height_px, view.width_px,
                                      view.height_px) for view in plan.views]
        self._bases = [np.array(view.basis) for view in plan.views]

    def render(self, data: mujoco.MjData, camera: mujoco.MjvCamera,
               option: mujoco.MjvOption) -> tuple[np.ndarray, np.ndarray]:
        """(H, W, 3) uint8 lens image and (H, W) uint8 window share of ``camera``'s view of ``data``."""
        renderer = self._renderer
        renderer.update_scene(data, camera=camera, scene_option=option)
        scene = renderer.scene
        eyes = scene.camera
        pos = (np.asarray(eyes[0].pos, float) + np.asarray(eyes[1].pos, float)) / 2.0  # the mono camera
        forward, up = np.asarray(eyes[0].forward, float), np.asarray(eyes[0].up, float)
        to_world = _basis(forward, up).T  # camera frame -> world
        near = min(float(eyes[0].frustum_near), NEAR_M)
        # One viewport per view in one context (mujoco.Renderer.render draws whole frames only), as it renders:
        context = renderer._mjr_context
        if renderer._gl_context:
            renderer._gl_context.make_current()
        for view, basis, rect in zip(self.plan.views, self._bases, self._rects):
            world = basis @ to_world.T  # the view's right, down, forward in the world
            width, height = view.width_px / self.plan.focal_px, view.height_px / self.plan.focal_px
            for eye in (eyes[0], eyes[1]):
                eye.pos = pos
                eye.forward = world[2]
                eye.up = -world[1]
                eye.frustum_near = near
                eye.frustum_center = near * (view.left + width / 2.0)
                eye.frustum_width = near * width / 2.0  # the half-width: MuJoCo 4.2 draws with it
                eye.frustum_top = -near * view.top
                eye.frustum_bottom = -near * (view.top + height)
            mujoco.mjr_render(rect, scene, context)
        mujoco.mjr_readPixels(self._atlas, None, mujoco.MjrRect(0, 0, self.plan.atlas_width_px,
                                                                self.plan.atlas_height_px), context)
        window = cv2.inRange(self._atlas, WINDOW_RGB, WINDOW_RGB)
        pixels = cv2.remap(self._atlas, self.plan.map1, self.plan.map2, cv2.INTER_LINEAR)
        return pixels, cv2.remap(window, self.plan.map1, self.plan.map2, cv2.INTER_LINEAR)
