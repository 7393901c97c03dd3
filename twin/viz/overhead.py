"""The video's overhead panel: the run's whole floor from straight above, the cars' fading trails,
the onboard camera's field of view, the sheet when raised, a scale bar and a legend.

The MuJoCo camera is orthographic and fixed for the whole run, framing every pose of both cars,
so a metre is the same number of pixels in every frame. The overlays are drawn with OpenCV on
the render, placed by the render's own camera (``mujoco.MjvGLCamera``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import cv2
import mujoco
import numpy as np

from twin.sim.onboard_camera import make_renderer
from twin.sim.physics import CAMERA, SHEET_BODY, TwinPhysics
from twin.sim.pose import Pose2D
from twin.viz.panels import FONT, RGB, SHEET_COLOR, TEXT

MARGIN_M = 0.45
"""Floor kept in view round every pose of the run."""
FOLLOWER_COLOR: RGB = (255, 190, 0)
LEADER_COLOR: RGB = (235, 50, 50)
VIEW_COLOR: RGB = (90, 200, 255)
BLIND_VIEW_COLOR: RGB = (170, 170, 170)
TRAIL_FADE_S = 4.0
"""A trail's segment fades from full strength to ``TRAIL_FLOOR`` over this many seconds."""
TRAIL_FLOOR = 0.3
VIEW_RANGE_M = 1.5
"""How far the camera's field of view is drawn on the floor."""
BOX: RGB = (20, 20, 20)


def pose_scene(physics: TwinPhysics, follower: Pose2D, leader: Pose2D, sheet_raised: bool) -> None:
    """Put both cars at these (recorded) poses and the sheet where it was; kinematics synced."""
    physics.place_follower(follower)
    physics.place_leader(leader)
    physics.sync_kinematics()
    physics.hold_sheet(sheet_raised)
    physics.sync_kinematics()


def onboard_view_deg(model: mujoco.MjModel) -> tuple[float, float]:
    """Azimuths of the onboard camera's left and right image edges, clockwise from straight ahead (left
    negative), from the model's sensor width, focal length and principal point (Eq. 13's edges)."""
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA)
    focal, _, principal, _ = model.cam_intrinsic[cam]
    half_width = model.cam_sensorsize[cam][0] / 2.0
    return (-math.degrees(math.atan((half_width - principal) / focal)),
            math.degrees(math.atan((half_width + principal) / focal)))


@dataclass(frozen=True)
class FloorView:
    """The rectangle of floor in view: its centre and half height (m)."""

    centre_x_m: float
    centre_y_m: float
    half_height_m: float

    @classmethod
    def fitting(cls, x_m: np.ndarray, y_m: np.ndarray, aspect: float) -> "FloorView":
        """The smallest view of ``aspect`` (width / height) holding every point, ``MARGIN_M`` round them."""
        x0, x1 = float(np.nanmin(x_m)) - MARGIN_M, float(np.nanmax(x_m)) + MARGIN_M
        y0, y1 = float(np.nanmin(y_m)) - MARGIN_M, float(np.nanmax(y_m)) + MARGIN_M
        return cls((x0 + x1) / 2, (y0 + y1) / 2, max((y1 - y0) / 2, (x1 - x0) / 2 / aspect))


def scale_bar_m(view_width_m: float) -> float:
    """A round length (1, 2 or 5 times a power of ten, m) of at most a fifth of the view's width.

    >>> scale_bar_m(3.0), scale_bar_m(12.0)
    (0.5, 2.0)
    """
    target = view_width_m / 5.0
    power = 10.0 ** math.floor(math.log10(target))
    return max(m * power for m in (1.0, 2.0, 5.0) if m * power <= target)


@dataclass(frozen=True)
class Track:
    """A path on the floor over the run, drawn as a trail that fades with age."""

    label: str
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    color: RGB
    width_px: int = 3
    fades: bool = True
    """A reference path (the recorded car's) is drawn at full strength throughout."""


class OverheadView:
    """Renders the floor holding ``floor_xy_m`` (every x and every y to keep in view) from above."""

    def __init__(self, physics: TwinPhysics, floor_xy_m: tuple[np.ndarray, np.ndarray],
                 size_px: tuple[int, int]) -> None:
        """``size_px``: (height, width); beyond the model's offscreen buffer (640x480) the buffer is enlarged,
        so give such a view a world with its own model (``TwinPhysics.from_world(own_model=True)``)."""
        model = physics.model.ptr
        height, width = size_px
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        self.physics = physics
        self.size_px = size_px
        self.floor = FloorView.fitting(*floor_xy_m, width / height)
        self.px_per_m = height / 2 / self.floor.half_height_m
        self.view_deg = onboard_view_deg(model)
        sheet = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, SHEET_BODY)
        self._sheet_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == sheet]
        self._renderer = make_renderer(model, height, width)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.orthographic = 1
        self._camera.elevation = -90.0
        self._camera.azimuth = 90.0  # image right along +x, up along +y
        self._camera.lookat[:] = (self.floor.centre_x_m, self.floor.centre_y_m, 0.0)
        # orthographic: the view's half height is the distance x tan(fovy / 2)
        self._camera.distance = self.floor.half_height_m / math.tan(math.radians(model.vis.global_.fovy / 2))
        self._pixels = np.empty(size_px + (3,), np.uint8)
        self._eye = np.zeros(2)
        self._right = np.array([1.0, 0.0])
        self._up = np.array([0.0, 1.0])

    def render(self, follower: Pose2D, leader: Pose2D, sheet_raised: bool) -> np.ndarray:
        """(H, W, 3) uint8 render of the room with both cars placed (and the sheet, if raised)."""
        pose_scene(self.physics, follower, leader, sheet_raised)
        self._renderer.update_scene(self.physics.data.ptr, camera=self._camera)
        gl = self._renderer.scene.camera[0]
        forward, up = np.array(gl.forward), np.array(gl.up)
        self._eye, self._up = np.array(gl.pos[:2]), up[:2]
        self._right = np.cross(forward, up)[:2]
        self.px_per_m = self.size_px[0] / 2 / float(gl.frustum_top)
        self._renderer.render(out=self._pixels)
        return self._pixels.copy()

    def to_px(self, xy_m: np.ndarray) -> np.ndarray:
        """(N, 2) floor points (m) -> (N, 2) (column, row) pixels of the last render."""
        offset = np.asarray(xy_m, float).reshape(-1, 2) - self._eye
        height, width = self.size_px
        return np.stack([width / 2 + (offset @ self._right) * self.px_per_m,
                         height / 2 - (offset @ self._up) * self.px_per_m], axis=1)

    def sheet_outlines_px(self) -> list[np.ndarray]:
        """The raised sheet's footprint, one closed (4, 2) pixel polygon per geom, at the last render."""
        d, model = self.physics.data.ptr, self.physics.model.ptr
        out = []
        for g in self._sheet_geoms:
            hx, hy = model.geom_size[g][:2]
            corners = np.array([[hx, hy, 0.0], [hx, -hy, 0.0], [-hx, -hy, 0.0], [-hx, hy, 0.0]])
            world = d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T
            out.append(self.to_px(world[:, :2]))
        return out

    def camera_xy_m(self) -> np.ndarray:
        """The onboard camera's floor position at the last render."""
        return self.physics.camera_position()[:2]

    def close(self) -> None:
        self._renderer.close()


def _point(p: np.ndarray) -> tuple[int, int]:
    return int(round(float(p[0]))), int(round(float(p[1])))


def _blend_lines(image: np.ndarray, segments: np.ndarray, color: RGB, width_px: int, strength: float) -> None:
    """Draw (N, 2, 2) pixel segments at ``strength`` (0-1) over ``image``, blending only their bounding box."""
    pad = width_px + 2
    height, width = image.shape[:2]
    x0, y0 = np.maximum(np.floor(segments.reshape(-1, 2).min(axis=0)).astype(int) - pad, 0)
    x1, y1 = np.minimum(np.ceil(segments.reshape(-1, 2).max(axis=0)).astype(int) + pad, (width, height))
    if x1 <= x0 or y1 <= y0:
        return
    roi = image[y0:y1, x0:x1]
    overlay = roi.copy()
    for a, b in segments - (x0, y0):
        cv2.line(overlay, _point(a), _point(b), color, width_px, cv2.LINE_AA)
    cv2.addWeighted(overlay, strength, roi, 1.0 - strength, 0, dst=roi)


def draw_trail(image: np.ndarray, track: Track, view: OverheadView, now_s: float) -> None:
    """``track`` up to ``now_s``, each segment fading with its age to ``TRAIL_FLOOR`` (if the track ``fades``)."""
    upto = int(np.searchsorted(track.t_s, now_s, side="right"))
    xy = np.stack([track.x_m[:upto], track.y_m[:upto]], axis=1)
    keep = np.all(np.isfinite(xy), axis=1)
    if keep.sum() < 2:
        return
    points, t_s = view.to_px(xy[keep]), np.asarray(track.t_s[:upto], float)[keep]
    segments = np.stack([points[:-1], points[1:]], axis=1)
    age_s = now_s - t_s[1:] if track.fades else np.zeros(len(segments))
    levels = np.round(np.clip(1.0 - age_s / TRAIL_FADE_S, TRAIL_FLOOR, 1.0), 1)  # a blend per level
    for level in np.unique(levels):
        _blend_lines(image, segments[levels == level], track.color, track.width_px, float(level))


def draw_view_wedge(image: np.ndarray, view: OverheadView, camera_xy_m: np.ndarray, yaw_deg: float,
                    seen: bool) -> None:
    """The onboard camera's horizontal field of view on the floor: filled faintly, edged; grey when blind."""
    left, right = view.view_deg
    world = np.radians(yaw_deg - np.linspace(left, right, 17))  # clockwise azimuth -> world angle
    rim = camera_xy_m + VIEW_RANGE_M * np.stack([np.cos(world), np.sin(world)], axis=1)
    poly = np.round(view.to_px(np.vstack([camera_xy_m[None], rim]))).astype(np.int32)
    color = VIEW_COLOR if seen else BLIND_VIEW_COLOR
    overlay = image.copy()
    cv2.fillPoly(overlay, [poly], color, cv2.LINE_AA)
    cv2.addWeighted(overlay, 0.22, image, 0.78, 0, dst=image)
    cv2.polylines(image, [poly], True, color, 1, cv2.LINE_AA)


def draw_sheet(image: np.ndarray, view: OverheadView) -> None:
    """The raised sheet's outline, thick, in ``SHEET_COLOR``."""
    for poly in view.sheet_outlines_px():
        cv2.polylines(image, [np.round(poly).astype(np.int32)], True, SHEET_COLOR, 3, cv2.LINE_AA)


def draw_scale_bar(image: np.ndarray, px_per_m: float) -> None:
    """A round length at the bottom left, white on a dark box."""
    height, width = image.shape[:2]
    length_m = scale_bar_m(width / px_per_m)
    length_px = int(round(length_m * px_per_m))
    x0, y0 = 16, height - 20
    cv2.rectangle(image, (x0 - 8, y0 - 28), (x0 + length_px + 8, y0 + 12), BOX, -1)
    cv2.line(image, (x0, y0), (x0 + length_px, y0), (255, 255, 255), 3)
    for x in (x0, x0 + length_px):
        cv2.line(image, (x, y0 - 6), (x, y0 + 6), (255, 255, 255), 2)
    cv2.putText(image, f"{length_m:g} m", (x0, y0 - 11), FONT, 0.55, TEXT, 1, cv2.LINE_AA)


def draw_legend(image: np.ndarray, entries: Sequence[tuple[str, RGB]]) -> None:
    """A colour swatch and a name per entry, at the top right on a dark box."""
    width = image.shape[1]
    box_w = max(cv2.getTextSize(name, FONT, 0.5, 1)[0][0] for name, _ in entries) + 52
    x0 = width - box_w - 8
    cv2.rectangle(image, (x0, 8), (width - 8, 16 + 22 * len(entries)), BOX, -1)
    for i, (name, color) in enumerate(entries):
        y = 27 + 22 * i
        cv2.line(image, (x0 + 8, y - 5), (x0 + 32, y - 5), color, 4, cv2.LINE_AA)
        cv2.putText(image, name, (x0 + 42, y), FONT, 0.5, TEXT, 1, cv2.LINE_AA)


def overhead_image(view: OverheadView, follower: Pose2D, leader: Pose2D, *, now_s: float, seen: bool,
                   sheet_raised: bool, tracks: Sequence[Track], legend: Sequence[tuple[str, RGB]],
                   ) -> np.ndarray:
    """The overhead panel at ``now_s``: the render, the camera's view, the trails, the sheet, scale, legend."""
    image = view.render(follower, leader, sheet_raised)
    draw_view_wedge(image, view, view.camera_xy_m(), follower.yaw_deg, seen)
    for track in tracks:
        draw_trail(image, track, view, now_s)
    if sheet_raised:
        draw_sheet(image, view)
    draw_scale_bar(image, view.px_per_m)
    draw_legend(image, legend)
    return image


def legend_entries(tracks: Sequence[Track], any_sheet: bool) -> list[tuple[str, RGB]]:
    """The legend of ``overhead_image``: the tracks, the camera's view, the sheet if the run raised it."""
    entries = [(t.label, t.color) for t in tracks] + [("camera view (grey: no ball)", VIEW_COLOR)]
    return entries + ([("sheet (raised)", SHEET_COLOR)] if any_sheet else [])


def view_of_run(physics: TwinPhysics, tracks: Sequence[Track], size_px: tuple[int, int],
                extra_xy_m: Optional[tuple[np.ndarray, np.ndarray]] = None) -> OverheadView:
    """An ``OverheadView`` that holds every point of ``tracks`` (and ``extra_xy_m``)."""
    xs = [t.x_m for t in tracks] + ([extra_xy_m[0]] if extra_xy_m else [])
    ys = [t.y_m for t in tracks] + ([extra_xy_m[1]] if extra_xy_m else [])
    return OverheadView(physics, (np.concatenate(xs), np.concatenate(ys)), size_px)
