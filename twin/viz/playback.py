"""``twin view RUN_DIR``: a finished run played back in the web viewer, with play, pause and a time slider.

The scene is posed from the run's recorded ground truth (``telemetry.csv``: the follower's and
the truck's poses and the sheet, per frame, moved part of the way to the next frame in between);
the panel shows the frame and mask of ``frames.npz`` when the run kept them, and the traces.
A twin run, a sweep's kept cell and a re-enactment's twin run can be shown; a folder without
recorded poses gets one line saying what to run first.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from controller.runfolder import check_complete
from controller.runlog import CSV_NAME, RecordedRun, load_run
from twin.sim.physics import TwinPhysics
from twin.sim.world import BALLS, WorldOptions
from twin.viz.overhead import pose_scene
from twin.viz.render import pose_between
from twin.viz.viewer_panels import TRACE_COLUMNS, WINDOW_S, PanelSnapshot, Playback, PlaybackControl
from twin.viz.web_viewer import MAX_STREAM_HZ, ViewOptions, WebView, check_port_free

POSE_COLUMNS = ("follower_x_m", "follower_y_m", "follower_yaw_deg", "leader_x_m", "leader_y_m", "leader_yaw_deg",
                "sheet_raised")


def viewable_run_dir(path: Path) -> Path:
    """The run folder with recorded poses that ``path`` is or holds (a re-enactment's twin run);
    ``ValueError`` saying what to run first when there is none."""
    path = Path(path)
    check_complete(path)
    if (path / CSV_NAME).is_file():
        return path
    if (path / "runs").is_dir() and (path / "results.csv").is_file():
        raise ValueError(f"{path}: a sweep's folder; view one of its cells: twin view {path / 'runs'}/KEY "
                         "(`twin sweep --keep-runs` keeps them)")
    inner = sorted(p.parent for p in path.glob(f"*/{CSV_NAME}"))
    if len(inner) == 1:
        return inner[0]
    raise ValueError(f"{path}: no {CSV_NAME}; expected a `twin run` folder, a re-enactment or a sweep cell")


@dataclass
class PlayedRun:
    """A run's columns, frames and ball, as playback needs them."""

    columns: dict[str, np.ndarray]
    camera: Optional[np.ndarray]
    masks: Optional[np.ndarray]
    ball: str

    @classmethod
    def load(cls, run_dir: Path) -> "PlayedRun":
        run_dir = viewable_run_dir(run_dir)
        run: RecordedRun = load_run(run_dir)
        missing = [c for c in POSE_COLUMNS if c not in run.log]
        if missing:
            raise ValueError(f"{run_dir}: a recorded run without the twin's poses ({missing[0]} missing); "
                             f"re-enact it first: twin reenact {run_dir} --out OUT, then twin view OUT")
        if len(run.log["t_s"]) == 0:
            raise ValueError(f"{run_dir / CSV_NAME}: no frames")
        return cls(run.log, run.camera, run.mask, _ball(run_dir))


def _ball(run_dir: Path) -> str:
    """The run's ball from its ``summary.json`` (the yellow one when it does not say)."""
    try:
        ball = json.loads((run_dir / "summary.json").read_text(encoding="utf-8")).get("ball", "yellow")
    except (OSError, ValueError, AttributeError):
        return "yellow"
    return ball if ball in BALLS else "yellow"


class Playhead:
    """The time being shown: it runs at ``speed`` while playing, stops at the end, jumps on a seek."""

    def __init__(self, t_s: np.ndarray, speed: float = 1.0) -> None:
        self.t_s, self.speed = t_s, speed
        self.start_s, self.end_s = float(t_s[0]), float(t_s[-1])
        self.position_s, self.playing = self.start_s, True

    def apply(self, control: PlaybackControl) -> None:
        if control.seek_s is not None and math.isfinite(control.seek_s):
            self.position_s = min(max(float(control.seek_s), self.start_s), self.end_s)
        if control.playing is not None:
            if control.playing and self.position_s >= self.end_s:
                self.position_s = self.start_s  # play at the end starts again
            self.playing = bool(control.playing)

    def advance(self, wall_s: float) -> None:
        if self.playing:
            self.position_s = min(self.position_s + wall_s * self.speed, self.end_s)
            self.playing = self.position_s < self.end_s

    def rows(self) -> tuple[int, int, float]:
        """The frame at or before the position, the next one, and how far between them it is."""
        i = max(int(np.searchsorted(self.t_s, self.position_s, side="right")) - 1, 0)
        j = min(i + 1, len(self.t_s) - 1)
        span = self.t_s[j] - self.t_s[i]
        return i, j, float(min(max((self.position_s - self.t_s[i]) / span, 0.0), 1.0)) if span > 0 else 0.0


def _panel(run: PlayedRun, playhead: Playhead, i: int) -> PanelSnapshot:
    t = run.columns["t_s"]
    first = int(np.searchsorted(t, playhead.position_s - WINDOW_S))
    traces = {name: np.asarray(run.columns[name][first:i + 1], float)
              for name in ("t_s", *TRACE_COLUMNS) if name in run.columns}
    return PanelSnapshot(playhead.position_s,
                         None if run.camera is None else np.asarray(run.camera[i]),
                         None if run.masks is None else np.asarray(run.masks[i]),
                         traces, Playback(playhead.end_s, playhead.playing))


def play(run_dir: Path, options: ViewOptions = ViewOptions(), *, speed: float = 1.0) -> None:
    """Serve ``run_dir`` until Ctrl-C (``KeyboardInterrupt``) or the viewer stops."""
    check_port_free(options.host, options.port)
    run = PlayedRun.load(run_dir)
    physics = TwinPhysics.from_world(WorldOptions(ball=run.ball))
    playhead = Playhead(run.columns["t_s"], speed)
    cols = run.columns
    with WebView(physics.model.ptr, options, title=f"twin view {Path(run_dir).name}") as view:
        print(view.announce(), flush=True)
        view.wait_for_browser()
        last_s = time.monotonic()
        while view.running:
            now_s = time.monotonic()
            for control in view.controls():
                playhead.apply(control)
            playhead.advance(now_s - last_s)
            last_s = now_s
            i, j, w = playhead.rows()
            pose_scene(physics, pose_between(cols, "follower", i, j, w), pose_between(cols, "leader", i, j, w),
                       bool(cols["sheet_raised"][i]))
            view.show(physics.data.ptr, lambda: _panel(run, playhead, i), force=True)
            time.sleep(1.0 / MAX_STREAM_HZ)
