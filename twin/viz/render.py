"""Videos of finished runs (``twin render DIR``, ``twin run --video``): the whole run's floor from
above, re-rendered from the logged poses with both cars' trails (``twin.viz.overhead``), beside the
onboard frame, its mask and the log (``twin.viz.panels``), in ``twin.viz.video``'s 1280x720 layout.

The overhead view can run at a multiple of the camera's rate: in between two frames the poses are
interpolated linearly (yaw along the shorter arc).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np

from controller.params import PerceptionParams, load_params
from controller.runfolder import RunFolder, check_complete
from controller.runlog import CSV_NAME, NPZ_NAME, PARAMS_NAME, load_run
from twin.sim.limits import MAX_OVERHEAD_FACTOR
from twin.sim.physics import Pose2D, TwinPhysics
from twin.sim.world import WorldOptions
from twin.viz.overhead import (
    FOLLOWER_COLOR,
    LEADER_COLOR,
    OverheadView,
    Track,
    legend_entries,
    overhead_image,
    pose_scene,
    view_of_run,
)
from twin.viz.panels import TIMELINE_KEY, ball_states, camera_panel, frame_marks, log_lines, log_panel, mask_panel
from twin.viz.video import LOG_SIZE_PX, OVERHEAD_SIZE_PX, RunVideo, compose

Columns = Mapping[str, np.ndarray]

__all__ = ["pose_scene"]  # here for twin.viz.playback, at home in twin.viz.overhead

OVERHEAD_TITLE = "Overhead: the twin's truth over the whole run"
CAMERA_TITLE = "Car's camera: + peak, o centroid"
MASK_TITLE = "Mask (Eq. 11), window R_s"
LOG_TITLE = "Controller log"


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
    perception: Optional[PerceptionParams] = None
    """The run's perception (marks the peak, centroid and search window); None: the defaults for ``ball``."""

    def perception_params(self) -> PerceptionParams:
        return self.perception or PerceptionParams(color=self.ball)


def load_run_frames(run_dir: str | Path) -> RunFrames:
    """A finished ``twin run`` folder through ``controller.runlog.load_run``, with ``summary.json``'s camera rate and
    ball and ``params.toml``'s perception."""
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
    perception = load_params(run_dir / PARAMS_NAME).perception if (run_dir / PARAMS_NAME).is_file() else None
    return RunFrames(run.log, run.camera, run.mask, camera_hz, ball, perception)


def pose_between(cols: Columns, prefix: str, i: int, j: int, w: float) -> Pose2D:
    """The pose (``prefix``: follower or leader) of row i, moved a share ``w`` of the way to row j."""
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
    """``overhead_factor`` if it is a whole number in 1-``MAX_OVERHEAD_FACTOR``, else ``ValueError`` naming ``name``."""
    if isinstance(overhead_factor, bool) or not isinstance(overhead_factor, int) \
            or not 1 <= overhead_factor <= MAX_OVERHEAD_FACTOR:
        raise ValueError(f"{name}: must be a whole number in 1-{MAX_OVERHEAD_FACTOR}, got {overhead_factor!r}")
    return overhead_factor


def run_tracks(cols: Columns, follower: str = "follower") -> tuple[Track, Track]:
    """The follower's (named ``follower``) and the truck's paths of a twin run: its ground-truth poses."""
    t = np.asarray(cols["t_s"], float)
    return (Track(follower, t, cols["follower_x_m"], cols["follower_y_m"], FOLLOWER_COLOR, 4),
            Track("truck", t, cols["leader_x_m"], cols["leader_y_m"], LEADER_COLOR))


def render_video(run: RunFrames, path: str | Path, *, overhead_factor: int = 1, progress: bool = False) -> Path:
    """Write the run's MP4: ``overhead_factor`` overhead frames per camera frame, at that multiple of its rate."""
    check_overhead_factor(overhead_factor)
    cols = run.columns
    t = np.asarray(cols["t_s"], float)
    n = len(t)
    physics = TwinPhysics.from_world(WorldOptions(ball=run.ball), own_model=True)  # the overhead's larger buffer
    tracks = run_tracks(cols)
    view = view_of_run(physics, tracks, OVERHEAD_SIZE_PX)
    sheet, visible = np.asarray(cols["sheet_raised"], bool), np.asarray(cols["visible"], bool)
    legend = legend_entries(tracks, bool(sheet.any()))
    timelines = [(TIMELINE_KEY, t, ball_states(visible, cols["coasting"]))]
    perception = run.perception_params()
    rates = frame_rates_hz(t)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n, unit="frame", desc="video", leave=False)
    try:
        with RunVideo(path, fps=run.camera_hz * overhead_factor) as video:
            for i in range(n):
                row = {name: values[i] for name, values in cols.items()}
                frame = np.asarray(run.camera[i])
                marks = frame_marks(frame, perception, np.asarray(run.masks[i]))
                camera, mask = camera_panel(frame, marks), mask_panel(frame, marks)
                log = log_panel(LOG_SIZE_PX, log_lines(row, rates[i]),
                                [("duty left", row["duty_left"]), ("duty right", row["duty_right"])], timelines, t[i])
                j = min(i + 1, n - 1)
                for k in range(overhead_factor):
                    w = k / overhead_factor
                    overhead = overhead_image(view, pose_between(cols, "follower", i, j, w),
                                              pose_between(cols, "leader", i, j, w), now_s=(1 - w) * t[i] + w * t[j],
                                              seen=bool(visible[i]), sheet_raised=bool(sheet[i]), tracks=tracks,
                                              legend=legend)
                    video.add(compose((OVERHEAD_TITLE, overhead), (CAMERA_TITLE, camera), (MASK_TITLE, mask),
                                      (LOG_TITLE, log)))
                if bar is not None:
                    bar.update(1)
    finally:
        view.close()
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


def render_overhead(follower_pose: Pose2D, leader_pose: Pose2D, *, size_px: tuple[int, int] = (240, 320),
                    world: Optional[WorldOptions] = None, sheet_raised: bool = False) -> np.ndarray:
    """One overhead view, (height, width, 3) uint8 of ``size_px``, framing both cars at these poses."""
    physics = TwinPhysics.from_world(world or WorldOptions(), own_model=max(size_px) > 480)  # a larger buffer
    physics.reset()
    view = OverheadView(physics, (np.array([follower_pose.x_m, leader_pose.x_m]),
                                  np.array([follower_pose.y_m, leader_pose.y_m])), size_px)
    try:
        return view.render(follower_pose, leader_pose, sheet_raised)
    finally:
        view.close()
