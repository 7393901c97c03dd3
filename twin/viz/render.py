"""Videos of finished runs: the overhead view re-rendered from the logged poses, beside the
onboard frames, the target mask and the telemetry (``twin render DIR``, ``twin run --video``).

The overhead camera is a free MuJoCo camera above the midpoint of the two cars, raised
until both fit in its view. It can run at a multiple of the camera's rate: in between
two frames the poses are interpolated linearly (yaw along the shorter arc).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

import mujoco
import numpy as np

from controller.runfolder import RunFolder, check_complete
from controller.runlog import CSV_NAME, NPZ_NAME, load_run
from twin.sim.onboard_camera import make_renderer
from twin.sim.physics import Pose2D, TwinPhysics
from twin.viz.video import RunVideo, text_lines
from twin.sim.world import WorldOptions

Columns = Mapping[str, np.ndarray]

OVERHEAD_SIZE_PX = (240, 320)
"""(height, width) of the overhead view."""
OVERHEAD_FOVY_DEG = 45.0
MARGIN_M = 0.35
"""Floor kept in view around the two cars."""


@dataclass(frozen=True)
class RunFrames:
    """A finished run: its telemetry columns and onboard frames with masks."""

    columns: Columns
    camera: Sequence[np.ndarray]
    """(N, H, W, 3) uint8 frames: an array, or a run folder's ``FrameStack`` read frame by frame."""
    masks: Sequence[np.ndarray]
    """(N, H, W) bool target masks, likewise."""
    camera_hz: float
    ball: str = "yellow"


def load_run_frames(run_dir: str | Path) -> RunFrames:
    """A finished ``twin run`` folder through ``controller.runlog.load_run``, with ``summary.json``'s camera rate and ball."""
    run_dir = Path(run_dir)
    check_complete(run_dir)
    for name in (CSV_NAME, NPZ_NAME, "summary.json"):
        if not (run_dir / name).is_file():
            hint = " (run with --save-frames or --video)" if name == NPZ_NAME else ""
            raise ValueError(f"{run_dir}: no {name}{hint}")
    run = load_run(run_dir)
    if "follower_x_m" not in run.log:
        raise ValueError(f"{run_dir}: telemetry.csv has no ground-truth poses; is it a twin run?")
    if run.mask is None:
        raise ValueError(f"{run_dir / NPZ_NAME}: no 'mask' array; the video shows the target masks")
    summary_path = run_dir / "summary.json"
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
        camera_hz, ball = float(summary["camera_hz"]), summary.get("ball", "yellow")
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise ValueError(f"{summary_path}: unreadable ({type(err).__name__}: {err})") from None
    if not (math.isfinite(camera_hz) and camera_hz > 0):
        raise ValueError(f"{summary_path}: camera_hz must be a positive rate, got {camera_hz!r}")
    return RunFrames(run.log, run.camera, run.mask, camera_hz, ball)


class OverheadCamera:
    """Renders the floor from above, framing both cars."""

    def __init__(self, physics: TwinPhysics, size_px: tuple[int, int] = OVERHEAD_SIZE_PX) -> None:
        self.physics = physics
        self._renderer = make_renderer(physics.model.ptr, *size_px)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._camera.elevation = -75.0
        self._camera.azimuth = 90.0
        physics.model.ptr.vis.global_.fovy = OVERHEAD_FOVY_DEG
        aspect = size_px[1] / size_px[0]
        self._half_view = math.tan(math.radians(OVERHEAD_FOVY_DEG / 2))  # of the shorter side
        self._aspect = aspect
        self._pixels = np.empty(size_px + (3,), np.uint8)

    def render(self, follower: Pose2D, leader: Pose2D, sheet_raised: bool) -> np.ndarray:
        """(H, W, 3) uint8 view with both cars in frame."""
        p = self.physics
        p.place_follower(follower)
        p.place_leader(leader)
        p.sync_kinematics()
        p.hold_sheet(sheet_raised)
        p.sync_kinematics()
        dx, dy = leader.x_m - follower.x_m, leader.y_m - follower.y_m
        half_x = abs(dx) / 2 + MARGIN_M  # image width runs along x (azimuth 90)
        half_y = abs(dy) / 2 + MARGIN_M
        self._camera.lookat[:] = ((follower.x_m + leader.x_m) / 2, (follower.y_m + leader.y_m) / 2, 0.05)
        self._camera.distance = max(half_y, half_x / self._aspect) / self._half_view
        self._renderer.update_scene(p.data.ptr, camera=self._camera)
        self._renderer.render(out=self._pixels)
        return self._pixels.copy()

    def close(self) -> None:
        self._renderer.close()


def _pose(cols: Columns, prefix: str, i: int, j: int, w: float) -> Pose2D:
    """The pose of row i, moved a share ``w`` of the way to row j."""
    x = (1 - w) * cols[f"{prefix}_x_m"][i] + w * cols[f"{prefix}_x_m"][j]
    y = (1 - w) * cols[f"{prefix}_y_m"][i] + w * cols[f"{prefix}_y_m"][j]
    a, b = cols[f"{prefix}_yaw_deg"][i], cols[f"{prefix}_yaw_deg"][j]
    turn = (b - a + 180.0) % 360.0 - 180.0
    return Pose2D(float(x), float(y), float(a + w * turn))


def frame_rates_hz(t_s: np.ndarray) -> np.ndarray:
    """1 / (time since the previous frame); NaN for the first."""
    rates = np.full(len(t_s), np.nan)
    dt = np.diff(t_s)
    rates[1:] = np.where(dt > 0, 1.0 / np.where(dt > 0, dt, 1.0), np.nan)
    return rates


def check_overhead_factor(overhead_factor: object, name: str = "overhead_factor") -> int:
    """``overhead_factor`` if it is a whole number >= 1, else ``ValueError`` naming ``name``."""
    if isinstance(overhead_factor, bool) or not isinstance(overhead_factor, int) or overhead_factor < 1:
        raise ValueError(f"{name}: must be a whole number >= 1, got {overhead_factor!r}")
    return overhead_factor


def render_video(run: RunFrames, path: str | Path, *, overhead_factor: int = 1, progress: bool = False) -> Path:
    """Write the run's MP4: ``overhead_factor`` overhead frames per camera frame, at that multiple of its rate."""
    check_overhead_factor(overhead_factor)
    cols = run.columns
    n = len(cols["t_s"])
    physics = TwinPhysics.from_world(WorldOptions(ball=run.ball), own_model=True)  # the overhead fovy below
    overhead = OverheadCamera(physics)
    rates = frame_rates_hz(cols["t_s"])
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n, unit="frame", desc="video", leave=False)
    try:
        with RunVideo(path, fps=run.camera_hz * overhead_factor) as video:
            for i in range(n):
                row = {name: values[i] for name, values in cols.items()}
                lines = text_lines(row, rates[i])
                j = min(i + 1, n - 1)
                for k in range(overhead_factor):
                    w = k / overhead_factor
                    view = overhead.render(_pose(cols, "follower", i, j, w), _pose(cols, "leader", i, j, w),
                                           bool(cols["sheet_raised"][i]))
                    video.add(view, run.camera[i], run.masks[i], lines)
                if bar is not None:
                    bar.update(1)
    finally:
        overhead.close()
        if bar is not None:
            bar.close()
    return Path(path)


def render_run_dir(run_dir: str | Path, out_path: Optional[str | Path] = None, *,
                   overhead_factor: int = 1, progress: bool = False) -> Path:
    """``twin render DIR``: DIR/run.mp4 (or ``out_path``) from the run's files.

    The run folder is locked while the video is written (under a temporary name, renamed at the end).
    """
    check_overhead_factor(overhead_factor)
    run_dir = Path(run_dir)
    check_complete(run_dir)  # before the lock, which would make a missing folder
    path = Path(out_path or run_dir / "run.mp4")
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, expected a video file name")
    if not path.parent.is_dir():
        raise ValueError(f"{path}: no such folder {path.parent}")
    with RunFolder(run_dir, mark=False) as folder:
        render_video(load_run_frames(run_dir), folder.part(path), overhead_factor=overhead_factor, progress=progress)
        folder.commit()
    return path


def render_overhead(follower_pose: Pose2D, leader_pose: Pose2D, *, size_px: tuple[int, int] = OVERHEAD_SIZE_PX,
                    world: Optional[WorldOptions] = None, sheet_raised: bool = False) -> np.ndarray:
    """One overhead view, (height, width, 3) uint8 of ``size_px``, framing both cars at these poses."""
    physics = TwinPhysics.from_world(world or WorldOptions())
    physics.reset()
    camera = OverheadCamera(physics, size_px)
    try:
        return camera.render(follower_pose, leader_pose, sheet_raised)
    finally:
        camera.close()
