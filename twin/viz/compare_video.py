"""The video of a recorded run beside the twin's re-enactment of it: where both followers were on
the floor (the twin's truth, and the recorded car's path), the recorded onboard frame and the
twin's, each with Eq. 10's peak and the mask's centroid, and both logs' lines and timelines."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np

from controller.params import PerceptionParams
from twin.sim.physics import TwinPhysics
from twin.sim.world import WorldOptions
from twin.viz.overhead import Track, legend_entries, overhead_image, view_of_run
from twin.viz.panels import LOST, SEEN, TEXT, LogLine, ball_states, camera_panel, fmt, frame_marks, log_panel
from twin.viz.render import pose_between, run_tracks
from twin.viz.video import LOG_SIZE_PX, OVERHEAD_SIZE_PX, RunVideo, compose

Columns = Mapping[str, np.ndarray]

COMPARE_OVERHEAD_TITLE = "Overhead: the twin (truth) and the recorded car"
REAL_TITLE = "Recorded camera: + peak, o centroid"
TWIN_TITLE = "Twin's camera: + peak, o centroid"
LOG_TITLE = "Both logs"
REAL_TRACK_COLOR = (250, 250, 250)


@dataclass(frozen=True)
class ComparedRun:
    """A recorded run and the twin's re-enactment, frame by frame at the logged times."""

    table: Columns
    """``t_s`` and ``real_X``/``twin_X`` columns (``calibration.runs.log_compare``)."""
    twin: Columns
    """The twin's run: its telemetry with the ground-truth poses."""
    twin_frames: Sequence[np.ndarray]
    twin_masks: Sequence[np.ndarray]
    real_frames: Optional[Sequence[np.ndarray]]
    perception: PerceptionParams
    real_path: Optional[Track] = None
    """The recorded follower on the twin's floor, where known."""
    ball: str = "yellow"


def _side(table: Columns, which: str, i: int) -> list[LogLine]:
    seen = bool(table[f"{which}_visible"][i])
    sight = f"{fmt(table[f'{which}_range_m'][i], '.2f')} m  {fmt(table[f'{which}_angle_deg'][i], '+5.1f')} deg"
    return [LogLine("recorded" if which == "real" else "twin", sight if seen else "no ball", SEEN if seen else LOST),
            LogLine("  duties", f"L {fmt(table[f'{which}_duty_left'][i], '.2f')}   "
                                f"R {fmt(table[f'{which}_duty_right'][i], '.2f')}", TEXT)]


def compare_lines(table: Columns, i: int) -> list[LogLine]:
    """The log panel of frame ``i``: the time, each log's sighting and duties, their difference."""
    lines = [LogLine("time", f"{table['t_s'][i]:.2f} s   frame {i}"), *_side(table, "real", i),
             *_side(table, "twin", i)]
    if table["real_visible"][i] and table["twin_visible"][i]:
        lines.append(LogLine("twin - rec.", f"{table['twin_range_m'][i] - table['real_range_m'][i]:+.2f} m  "
                                            f"{table['twin_angle_deg'][i] - table['real_angle_deg'][i]:+5.1f} deg"))
    return lines


def render_compare_video(run: ComparedRun, path: str | Path) -> Path:
    """Write the comparison's MP4 at the logged frames' median rate."""
    table, twin = run.table, run.twin
    t = np.asarray(table["t_s"], float)
    fps = 1.0 / max(float(np.median(np.diff(t))), 1e-3)
    physics = TwinPhysics.from_world(WorldOptions(ball=run.ball), own_model=True)
    tracks = list(run_tracks(twin, "twin's follower")) + ([run.real_path] if run.real_path is not None else [])
    view = view_of_run(physics, tracks, OVERHEAD_SIZE_PX)
    sheet = np.asarray(twin["sheet_raised"], bool)
    legend = legend_entries(tracks, bool(sheet.any()))
    timelines = [("recorded car: green seen, red lost", t, ball_states(table["real_visible"])),
                 ("twin: green seen, orange coasting, red lost", t,
                  ball_states(table["twin_visible"], twin.get("coasting")))]
    try:
        with RunVideo(path, fps) as video:
            for i in range(len(t)):
                twin_frame = np.asarray(run.twin_frames[i])
                twin_marks = frame_marks(twin_frame, run.perception, np.asarray(run.twin_masks[i]))
                twin_panel = camera_panel(twin_frame, twin_marks)
                if run.real_frames is not None:
                    real_frame = np.asarray(run.real_frames[i])
                    real_panel = camera_panel(real_frame, frame_marks(real_frame, run.perception))
                else:
                    real_panel = np.zeros_like(twin_panel)
                follower, leader = pose_between(twin, "follower", i, i, 0.0), pose_between(twin, "leader", i, i, 0.0)
                overhead = overhead_image(view, follower, leader, now_s=t[i], seen=bool(table["twin_visible"][i]),
                                          sheet_raised=bool(sheet[i]), tracks=tracks, legend=legend)
                log = log_panel(LOG_SIZE_PX, compare_lines(table, i), [], timelines, t[i])
                video.add(compose((COMPARE_OVERHEAD_TITLE, overhead), (REAL_TITLE, real_panel),
                                  (TWIN_TITLE, twin_panel), (LOG_TITLE, log)))
    finally:
        view.close()
    return Path(path)
