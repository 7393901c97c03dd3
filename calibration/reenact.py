"""Re-enact a recorded run in the twin, closed loop, and hold it against the run's own log.

The twin's follower starts at rest at the log's t = 0 where ``twin replay-duties`` starts it
(``replay_duties.START``, a twin-made run: where its scenario started it). The truck moves along
the run's leader path: a twin-made run's own truth, a given ``leader_path.csv``, or the path
``calibration.leader_path`` rebuilds from the log (the follower driven through the logged duties,
plus the logged range and angle). The camera captures at the logged times, and the controller
runs with the run's own settings: its ``params.toml`` (the 2019 runs: the ``flown2019`` preset),
the filter on or off as the log says. A blind span of the log whose path keeps the ball inside the
camera's field of view (Eq. 13's image edges) was an obscuration, the sheet of Section VI, and the
twin's sheet is held up over it; a blind span that leaves the view needs no sheet.

The 2019 runs are re-enacted on the physics fitted to them (``calibration/twin_runs2019.toml``,
which turns at the runs' pivot rate), unless ``--params`` gives another ``[twin]`` table.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional

import numpy as np

from calibration.leader_path import reconstruct
from calibration.log_compare import Comparison, blind_spans, compare_logs
from calibration.replay_duties import START, drive_logged_duties
from controller.params import Params, PerceptionParams, load_params, preset
from controller.runlog import PARAMS_NAME, RecordedRun, load_run
from twin.camera import CameraConfig
from twin.leader_path import LeaderPath, read_leader_path, wrap_deg
from twin.physics import Pose2D, TwinPhysics
from twin.physics_params import FollowerPhysics, load_physics
from twin.scenarios import Scenario, get_scenario
from twin.world import WorldOptions

RUNS2019_PHYSICS = Path(__file__).with_name("twin_runs2019.toml")
"""The follower's physics fitted to the 2019 runs (``twin replay-duties``), used for logs without a ``[twin]`` table."""
DEFAULT_PRESET = "flown2019"
"""The controller of a log without ``params.toml``: what the 2019 car flew."""
SUMMARY_NAME = "summary.json"


@dataclass(frozen=True)
class Reenactment:
    """What a re-enactment runs: the scenario built from the run, and the settings."""

    run: RecordedRun
    scenario: Scenario
    params: Params
    params_source: str
    physics: Optional[FollowerPhysics]
    camera: CameraConfig
    seed: int
    path_source: str
    """``truth`` (a twin-made run), ``file`` (a given leader_path.csv) or ``log`` (rebuilt from the log)."""

    @property
    def frame_times_s(self) -> tuple[float, ...]:
        return tuple(float(t) for t in self.run.log["t_s"])


def _twin_summary(run: RecordedRun) -> Optional[dict]:
    path = run.path / SUMMARY_NAME
    if not path.is_file() or "leader_x_m" not in run.log:
        return None
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: unreadable ({err})") from None
    return summary if isinstance(summary, dict) else None


def _settings(run: RecordedRun, params_file: Optional[str], preset_name: Optional[str]
              ) -> tuple[Params, str, Optional[FollowerPhysics]]:
    """The controller params (the run's own unless given), their source, and the follower's physics."""
    recorded = run.path / PARAMS_NAME
    if params_file:
        params, source = load_params(params_file, preset(preset_name) if preset_name else None), params_file
        physics_file = params_file
    elif preset_name:
        params, source, physics_file = preset(preset_name), f"preset {preset_name}", None
    elif recorded.is_file():
        params, source, physics_file = load_params(recorded), str(recorded), str(recorded)
    else:
        params, source, physics_file = preset(DEFAULT_PRESET), f"preset {DEFAULT_PRESET} (the folder has no {PARAMS_NAME})", None
    physics = _physics_of(physics_file) if physics_file else None
    if physics is None and run.is_2019_log:
        physics = load_physics(RUNS2019_PHYSICS)
    kalman = run.kalman_on
    if kalman is not None and kalman != params.tracker.enabled:
        params = replace(params, tracker=replace(params.tracker, enabled=kalman))
    return params, source, physics


def _physics_of(path: str) -> Optional[FollowerPhysics]:
    """The ``[twin]`` table of a params file, or None when it has none."""
    import tomllib
    try:
        has_twin = "twin" in tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        has_twin = False  # load_params has already named what is wrong with the file
    return load_physics(path) if has_twin else None


def _camera(summary: Optional[dict]) -> CameraConfig:
    """The run's camera latency and jitter when it recorded them (a twin run), else the defaults."""
    camera = CameraConfig()
    if summary is None:
        return camera
    changes = {key: float(summary[name]) for key, name in (("latency_s", "latency_s"), ("jitter_s", "jitter_s"),
                                                            ("rate_hz", "camera_hz"))
               if isinstance(summary.get(name), (int, float))}
    return replace(camera, **changes)


def ball_ahead_m(physics: Optional[FollowerPhysics]) -> float:
    """How far the ball's centre sits ahead of the truck's origin along its heading (the model's offset)."""
    twin = TwinPhysics.from_world(WorldOptions(physics=physics) if physics else WorldOptions())
    twin.place_leader(Pose2D(0.0, 0.0, 0.0))
    twin.sync_kinematics()
    return float(twin.ball_position()[0])


def in_view(camera_x_m: np.ndarray, camera_y_m: np.ndarray, camera_yaw_deg: np.ndarray, ball_x_m: np.ndarray,
            ball_y_m: np.ndarray, perception: PerceptionParams) -> np.ndarray:
    """Whether the ball is within the image's width, Eq. 13: azimuth in [beta_0, beta_0 + 100 alpha_x]."""
    azimuth = wrap_deg(camera_yaw_deg - np.degrees(np.arctan2(ball_y_m - camera_y_m, ball_x_m - camera_x_m)))
    left, right = perception.beta0_deg, perception.beta0_deg + 100.0 * perception.alpha_x_deg_per_pct
    return (azimuth >= left) & (azimuth <= right)


def _obscured_spans(t_s: np.ndarray, visible: np.ndarray, in_sight: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The log's blind spans over which the ball stayed in view for most frames: (from, to) of the sheet."""
    spans = []
    for span in blind_spans(t_s, visible):
        frames = (t_s >= span.start_s) & (t_s < span.start_s + span.length_s) & ~visible
        end = span.start_s + span.length_s
        if frames.any() and np.mean(in_sight[frames]) > 0.5:
            spans.append((span.start_s, end if end > span.start_s else math.nextafter(end, math.inf)))
    return tuple(spans)


def _truth_path(run: RecordedRun) -> LeaderPath:
    log = run.log
    return LeaderPath(np.asarray(log["t_s"], float), np.asarray(log["leader_x_m"], float),
                      np.asarray(log["leader_y_m"], float), np.asarray(log["leader_yaw_deg"], float),
                      np.ones(run.n_frames, bool))


def _recorded_start(summary: dict) -> Pose2D:
    """Where a twin run's follower started: its summary's ``follower_start``, else its scenario's."""
    start = summary.get("follower_start")
    if isinstance(start, list) and len(start) == 3 and all(isinstance(v, (int, float)) for v in start):
        return Pose2D(*(float(v) for v in start))
    return get_scenario(str(summary.get("scenario"))).follower_start


def _raised_spans(t_s: np.ndarray, raised: np.ndarray) -> tuple[tuple[float, float], ...]:
    """A twin run's own sheet: up from each raised frame's time to the next frame's."""
    ends = np.append(t_s[1:], math.nextafter(float(t_s[-1]), math.inf))
    return tuple((float(a), float(b)) for a, b, up in zip(t_s, ends, raised) if up)


def prepare(run_dir: str | Path, *, params_file: Optional[str] = None, preset_name: Optional[str] = None,
            leader_path_csv: Optional[str] = None, seed: Optional[int] = None) -> tuple[Reenactment, dict]:
    """The re-enactment of a run folder, and the arrays of how its path was found (for ``leader_path.csv``)."""
    run = load_run(run_dir)
    t_s = np.asarray(run.log["t_s"], float)
    if run.n_frames < 2 or not np.all(np.isfinite(t_s)) or t_s[0] < 0 or np.any(np.diff(t_s) <= 0):
        raise ValueError(f"{run.path}: the logged times must be >= 2 finite, increasing values from 0 on")
    summary = _twin_summary(run)
    params, params_source, physics = _settings(run, params_file, preset_name)
    camera = _camera(summary)
    visible = np.asarray(run.log["visible"], bool)
    start = START
    if summary is not None and leader_path_csv is None:
        path, path_source = _truth_path(run), "truth"
        start = _recorded_start(summary)
        sheet = _raised_spans(t_s, np.asarray(run.log["sheet_raised"], bool)) if "sheet_raised" in run.log else ()
    else:
        drive = drive_logged_duties(t_s, np.asarray(run.log["duty_left"], float),
                                    np.asarray(run.log["duty_right"], float), physics=physics, camera=camera)
        yaw = drive.yaw_deg
        ahead = ball_ahead_m(physics)
        if leader_path_csv is not None:
            path, path_source = read_leader_path(leader_path_csv), "file"
        else:
            range_m = np.asarray(run.log.get("range_m", np.full(run.n_frames, np.nan)), float)
            angle_deg = np.asarray(run.log.get("angle_deg", np.full(run.n_frames, np.nan)), float)
            path = reconstruct(t_s, drive.camera_x_m, drive.camera_y_m, yaw, visible, range_m, angle_deg, ahead)
            path_source = "log"
        poses = np.array([path.pose_at(t) for t in t_s])
        ball_x = poses[:, 0] + ahead * np.cos(np.radians(poses[:, 2]))
        ball_y = poses[:, 1] + ahead * np.sin(np.radians(poses[:, 2]))
        sight = in_view(drive.camera_x_m, drive.camera_y_m, yaw, ball_x, ball_y, params.perception)
        sheet = _obscured_spans(t_s, visible, sight)
    first = path.pose_at(0.0)
    scenario = Scenario(
        name=f"reenact-{run.path.name}", description=f"re-enactment of {run.path}",
        duration_s=float(t_s[-1]), leader_start=Pose2D(*first), segments=(), sheet_raised_s=sheet,
        leader_path=path, start=start)
    if seed is None:
        seed = int(summary.get("seed", 0)) if summary is not None else 0
    return Reenactment(run, scenario, params, params_source, physics, camera, seed, path_source), {"path": path}


def comparison(reenactment: Reenactment, twin_columns: dict[str, np.ndarray]) -> Comparison:
    """The run's log against the twin's, frame by frame."""
    return compare_logs(reenactment.run.log, twin_columns)
