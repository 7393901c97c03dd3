"""Re-enact a recorded run in the twin, closed loop, and hold it against the run's own log.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/runs/reenact.py".
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from calibration.runs.ball_disc import BALL_DIAMETER_M, RangeScale, range_scale
from calibration.runs.leader_path_rebuild import reconstruct
from calibration.runs.log_compare import Comparison, compare_logs
from calibration.runs.replay_duties import START, TwinDrive, drive_logged_duties, increasing_times_s
from calibration.runs.sheet_fit import (
    SheetFit,
    SheetSpeed,
    check_sheet_speed,
    edge_frames,
    fit_sheet_speed,
    mask_px,
    seen_area_px,
    too_small_spans,
)
from controller.params import Params, PerceptionParams
from controller.replay import DEFAULT_PRESET
from controller.runlog import PARAMS_NAME, RecordedRun, load_run
from twin.run import RunConfig, RunResult, json_ready, run
from twin.run_summary import blind_spans
from twin.scenario.catalog import get_scenario
from twin.scenario.scenario_types import Scenario, check_sheet_speed_mps
from twin.sim.camera_config import CameraConfig
from twin.sim.chassis_params import ChassisParams
from twin.sim.command_params import command_params
from twin.sim.leader_path_file import LeaderPath, read_leader_path
from twin.sim.limits import MAX_SEED_RUNS
from twin.sim.onboard_camera import paired_capture_times
from twin.sim.physics import Pose2D
from twin.sim.world import camera_and_ball_offsets_m
from twin.viz.run_outputs import run_and_write

SUMMARY_NAME = "summary.json"


@dataclass(frozen=True)
class ReenactedScenario(Scenario):
    """A re-enacted run's scenario: its blind spans, the moving sheet (``sheet_speed_mps``) only over those the
    frames show as the sheet."""

    ball_too_small_s: tuple[tuple[float, float], ...] = ()
    """Spans of ``sheet_raised_s`` whose every frame kept part of the ball's mask under Eq. 12's minimum size: the
    ball too small for the car, not the sheet (``sheet_fit.too_small_spans``). The twin's far ball is larger (9-12 px
    against 4), so the sheet stands in there as the re-enactment did before: centred, up and down in an instant."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not set(self.ball_too_small_s) <= set(self.sheet_raised_s):
            raise ValueError(f"{self.name}: ball_too_small_s must be spans of sheet_raised_s")

    def sheet_edge_m(self, t_s: float, reach_m: float, half_width_m: float) -> Optional[float]:
        """``Scenario.sheet_edge_m`` over the sheet's spans; centred (``-half_width_m``) inside a too-small one."""
        if any(start <= t_s < end for start, end in self.ball_too_small_s):
            return -half_width_m
        return Scenario.sheet_edge_m(replace(self, sheet_raised_s=self.sheet_spans_s, ball_too_small_s=()), t_s,
                                     reach_m, half_width_m)

    @property
    def sheet_spans_s(self) -> tuple[tuple[float, float], ...]:
        """The spans the moving sheet covers: ``sheet_raised_s`` but the too-small ones."""
        return tuple(span for span in self.sheet_raised_s if span not in self.ball_too_small_s)


@dataclass(frozen=True)
class Reenactment:
    """What a re-enactment runs: the scenario built from the run, and the settings."""

    run: RecordedRun
    scenario: Scenario
    params: Params
    params_source: str
    physics: Optional[ChassisParams]
    camera: CameraConfig
    seed: int
    path_source: str
    """``truth`` (a twin-made run), ``file`` (a given leader_path.csv) or ``log`` (rebuilt from the log)."""
    range_scale: Optional[RangeScale] = None
    """What the logged ranges were multiplied by to place the ball (a path rebuilt from the log only)."""
    sheet_speed_source: str = "instant"
    """Where ``scenario.sheet_speed_mps`` came from: ``instant`` (None), ``given``, ``fitted`` (``sheet_fit``), or
    ``the run's scenario`` (a twin-made run's own)."""
    sheet_fit: Optional[SheetFit] = None

    @property
    def frame_times_s(self) -> tuple[float, ...]:
        return tuple(float(t) for t in self.run.log["t_s"])

    @property
    def capture_times_s(self) -> np.ndarray:
        """When the twin captures each frame: the logged time, earlier for the second of a pair
        (``CameraConfig.pair_lag_s``, ``twin.sim.onboard_camera.LoggedClock``), ties moved apart."""
        return increasing_times_s(paired_capture_times(self.frame_times_s, self.camera.pair_lag_s))

    @property
    def sheet_spans_s(self) -> tuple[tuple[float, float], ...]:
        """The spans a moving sheet slides over (``ReenactedScenario``: not those the ball was too small on)."""
        scenario = self.scenario
        return scenario.sheet_spans_s if isinstance(scenario, ReenactedScenario) else scenario.sheet_raised_s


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
              ) -> tuple[Params, str, Optional[ChassisParams]]:
    """The controller params (the run's own unless given: ``command_params``), their source, and the
    follower's physics: the params file's ``[twin]`` table, else None (the model's)."""
    choice, physics = command_params(params_file, preset_name, DEFAULT_PRESET, recorded=run.path / PARAMS_NAME)
    kalman = run.kalman_on
    params = choice.params if kalman is None else choice.params.with_kalman(kalman)
    return params, choice.source, physics


def _camera(summary: Optional[dict]) -> CameraConfig:
    """The run's camera latency and jitter when it recorded them (a twin run), else the defaults."""
    camera = CameraConfig()
    if summary is None:
        return camera
    changes = {key: float(summary[name]) for key, name in (("latency_s", "latency_s"), ("jitter_s", "jitter_s"),
                                                            ("rate_hz", "camera_hz"), ("pair_lag_s", "pair_lag_s"))
               if isinstance(summary.get(name), (int, float))}
    return replace(camera, **changes)


def ball_ahead_m() -> float:
    """How far the ball's centre sits ahead of the truck's origin along its heading (``truck.xml``'s offset)."""
    return -camera_and_ball_offsets_m()[1]


def image_azimuths_deg(perception: PerceptionParams) -> tuple[float, float]:
    """The azimuths of the image's left and right edges, Eq. 13: beta_0 and beta_0 + 100 alpha_x."""
    return perception.beta0_deg, perception.beta0_deg + 100.0 * perception.alpha_x_deg_per_pct


EDGE_MARGIN_DEG = 5.0
"""A ball last seen this far inside both image edges did not leave the view: something hid it."""


def obscured_spans(t_s: np.ndarray, visible: np.ndarray, angle_deg: np.ndarray,
                   perception: PerceptionParams) -> tuple[tuple[float, float], ...]:
    """The log's blind spans that began with the ball well inside the image: (from, to) of the sheet.

    The image spans Eq. 13's azimuths [beta_0, beta_0 + 100 alpha_x]; a ball that vanished within
    ``EDGE_MARGIN_DEG`` of an edge (or before any sighting) left the view, and needs no sheet.
    """
    left, right = (a + s * EDGE_MARGIN_DEG for a, s in zip(image_azimuths_deg(perception), (1, -1)))
    spans = []
    for start, end in blind_spans(t_s, visible):
        before = np.flatnonzero(visible & (t_s < start))
        if len(before) and left <= angle_deg[before[-1]] <= right:
            spans.append((start, end if end > start else math.nextafter(end, math.inf)))
    return tuple(spans)


def _truth_path(run: RecordedRun, t_s: np.ndarray) -> LeaderPath:
    """A twin-made run's truck, from its truth columns taken at ``t_s`` (its frames' capture times)."""
    log = run.log
    return LeaderPath(increasing_times_s(t_s), np.asarray(log["leader_x_m"], float),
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


def _moving_sheet(summary: dict) -> Optional[tuple[tuple[tuple[float, float], ...], float]]:
    """A twin-made run's sheet when it moved: its spans and speed from its summary.json (``sheet_raised_s``,
    ``sheet_speed_mps``), which its ``sheet_raised`` column (the sheet in front of part of the ball) cannot give
    back; None for an instant sheet. ``ValueError`` in one line for spans or a speed that are not valid."""
    speed, spans = summary.get("sheet_speed_mps"), summary.get("sheet_raised_s")
    if speed is None or not spans:
        return None
    try:
        parsed = tuple((float(a), float(b)) for a, b in spans)
    except (TypeError, ValueError):
        raise ValueError(f"summary.json: sheet_raised_s: expected [[from, to], ...], got {str(spans)[:40]!r}") from None
    if not all(0.0 <= a < b for a, b in parsed):
        raise ValueError(f"summary.json: sheet_raised_s: expected 0 <= from < to, got {str(spans)[:40]!r}")
    return parsed, check_sheet_speed_mps(speed, "summary.json: sheet_speed_mps")


RANGE_SCALE_BOUNDS = (0.1, 10.0)
"""The range scales a re-enactment takes."""


def logged_range_scale(run: RecordedRun, range_m: np.ndarray, perception: PerceptionParams,
                       given: Optional[float] = None) -> RangeScale:
    """How far the ball was over the logged ``range_m``: ``given``, else measured on the run's frames
    (``calibration.runs.ball_disc``), else 1 (a run folder without frames)."""
    if given is not None:
        return RangeScale(float(given), 0, "given")
    if run.camera is None:
        return RangeScale(1.0, 0, "no frames")
    return range_scale(run.camera, range_m, perception)


def _covering_path(leader_path_csv: str | Path, t_s: np.ndarray) -> LeaderPath:
    """The leader path of ``--leader-path``, refused unless it spans the run's frames (to half a frame interval)."""
    path = read_leader_path(leader_path_csv)
    slack_s = float(np.median(np.diff(t_s))) / 2
    if path.t_s[0] > t_s[0] + slack_s:
        raise ValueError(f"{leader_path_csv}: the path starts at {path.t_s[0]:g} s, after the run's first frame at "
                         f"{t_s[0]:g} s (the truck would stand still until then)")
    if path.t_s[-1] < t_s[-1] - slack_s:
        raise ValueError(f"{leader_path_csv}: the path ends at {path.t_s[-1]:g} s, before the run's last frame at "
                         f"{t_s[-1]:g} s (the truck would stand still after it)")
    return path


def prepare(run_dir: str | Path, *, params_file: Optional[str] = None, preset_name: Optional[str] = None,
            leader_path_csv: Optional[str] = None, seed: Optional[int] = None,
            range_scale_given: Optional[float] = None, pair_lag_s: Optional[float] = None
            ) -> tuple[Reenactment, Optional[TwinDrive]]:
    """The re-enactment of a run folder, and the open-loop drive through its duties that placed its
    sightings (None for a twin-made run, whose path is its truth). A path rebuilt from the log puts the
    ball at the logged range times ``logged_range_scale`` (``range_scale_given``, else the frames').
    ``pair_lag_s``: the second frame of a pair is this much older than its logged time (``CameraConfig.pair_lag_s``;
    None: the run's own, 0 for a 2019 log); the path, the sheet and the hidden frames are keyed at the captures."""
    run = load_run(run_dir)
    t_s = np.asarray(run.log["t_s"], float)
    if run.n_frames < 2 or not np.all(np.isfinite(t_s)) or t_s[0] < 0 or np.any(np.diff(t_s) <= 0):
        raise ValueError(f"{run.path}: the logged times must be >= 2 finite, increasing values from 0 on")
    summary = _twin_summary(run)
    drive = None
    params, params_source, physics = _settings(run, params_file, preset_name)
    camera = _camera(summary)
    if pair_lag_s is not None:
        camera = replace(camera, pair_lag_s=pair_lag_s)  # CameraConfig refuses a bad value in one line
    visible = np.asarray(run.log["visible"], bool)
    start = START
    scale = None
    sheet_speed = None
    too_small: tuple[tuple[float, float], ...] = ()
    if range_scale_given is not None:
        low, high = RANGE_SCALE_BOUNDS
        if not low <= range_scale_given <= high:  # NaN fails too
            raise ValueError(f"range scale: must be in [{low:g}, {high:g}], got {range_scale_given!r}")
        if leader_path_csv is not None or summary is not None:
            raise ValueError("range scale: only a truck path rebuilt from the log takes it (not a twin-made run's "
                             "own truth, nor --leader-path)")
    if summary is not None and leader_path_csv is None:
        capture_s = np.asarray(run.log["capture_t_s"], float) if "capture_t_s" in run.log else t_s
        path, path_source = _truth_path(run, capture_s), "truth"
        start = _recorded_start(summary)
        sheet = (_raised_spans(capture_s, np.asarray(run.log["sheet_raised"], bool)) if "sheet_raised" in run.log
                 else ())
        own = _moving_sheet(summary)
        if own is not None:
            sheet, sheet_speed = own
    else:
        drive = drive_logged_duties(t_s, np.asarray(run.log["duty_left"], float),
                                    np.asarray(run.log["duty_right"], float), physics=physics, camera=camera,
                                    render=False)
        capture_s = increasing_times_s(drive.capture_s)  # the logged times when the lag is 0
        yaw = drive.yaw_deg
        ahead = ball_ahead_m()
        range_m = np.asarray(run.log.get("range_m", np.full(run.n_frames, np.nan)), float)
        angle_deg = np.asarray(run.log.get("angle_deg", np.full(run.n_frames, np.nan)), float)
        sheet = obscured_spans(capture_s, visible, angle_deg, params.perception)
        if run.mask is not None:
            too_small = too_small_spans(capture_s, sheet, mask_px(run.mask))
        if leader_path_csv is not None:
            path, path_source = _covering_path(leader_path_csv, t_s), "file"
        else:
            hidden = np.array([any(a <= t < b for a, b in sheet) for t in capture_s], bool)
            scale = logged_range_scale(run, range_m, params.perception, range_scale_given)
            path = reconstruct(capture_s, drive.camera_x_m, drive.camera_y_m, yaw, visible, scale.scale * range_m,
                               angle_deg, ahead, view_deg=image_azimuths_deg(params.perception), hidden=hidden,
                               ball_diameter_m=BALL_DIAMETER_M[params.perception.color])
            path_source = "log"
    first = path.pose_at(0.0)
    scenario = ReenactedScenario(
        name=f"reenact-{run.path.name}", description=f"re-enactment of {run.path}",
        duration_s=float(t_s[-1]), leader_start=Pose2D(*first), segments=(), sheet_raised_s=sheet,
        leader_path=path, start=start, sheet_speed_mps=sheet_speed, ball_too_small_s=too_small)
    if seed is None:
        seed = int(summary.get("seed", 0)) if summary is not None else 0
    return Reenactment(run, scenario, params, params_source, physics, camera, seed, path_source, scale,
                       "instant" if sheet_speed is None else "the run's scenario"), drive


def area_column(log: dict) -> Optional[np.ndarray]:
    """The mask area each frame was seen with (0 where not seen), or None for a log without areas."""
    if "area_px" not in log or "visible" not in log:
        return None
    return seen_area_px(log["visible"], log["area_px"])


def fit_reenactment_sheet(reenactment: Reenactment, controller: Optional[str] = None) -> SheetFit:
    """The sheet's speed whose closed-loop re-enactments match the run's mask areas best on the frames next to
    its sheet spans (``calibration.runs.sheet_fit``)."""
    real = area_column(reenactment.run.log)
    if real is None:
        raise ValueError(f"{reenactment.run.path}: the log has no area_px column to fit the sheet's speed on")

    def twin_area(speed: Optional[float]) -> np.ndarray:
        moved = replace(reenactment, scenario=replace(reenactment.scenario, sheet_speed_mps=speed))
        columns = run(run_config(moved, save_frames=False, controller=controller)).columns
        return seen_area_px(columns["visible"], columns["area_px"])

    frames = edge_frames(reenactment.capture_times_s, reenactment.sheet_spans_s)  # not the too-small spans
    return fit_sheet_speed(twin_area, real, frames)


def with_sheet_speed(reenactment: Reenactment, choice: SheetSpeed = "auto",
                     controller: Optional[str] = None) -> Reenactment:
    """The re-enactment with its sheet's speed: ``instant``, the m/s given, or ``auto``: fitted for a run
    whose spans come from its blind frames (``fit_reenactment_sheet``; instant when the log has no mask
    areas, or no span is the sheet: ``ReenactedScenario.ball_too_small_s``), the run's own for a twin-made one."""
    choice = check_sheet_speed(choice)
    scenario = reenactment.scenario
    if not scenario.sheet_raised_s or (choice == "auto" and reenactment.path_source == "truth"):
        return reenactment
    if choice == "auto" and (area_column(reenactment.run.log) is None or not reenactment.sheet_spans_s):
        choice = "instant"
    if choice == "instant":
        return replace(reenactment, scenario=replace(scenario, sheet_speed_mps=None), sheet_speed_source="instant",
                       sheet_fit=None)
    if choice == "auto":
        fit = fit_reenactment_sheet(reenactment, controller)
        return replace(reenactment, scenario=replace(scenario, sheet_speed_mps=fit.speed_mps),
                       sheet_speed_source="fitted", sheet_fit=fit)
    return replace(reenactment, scenario=replace(scenario, sheet_speed_mps=float(choice)), sheet_speed_source="given",
                   sheet_fit=None)


def comparison(reenactment: Reenactment, twin_columns: dict[str, np.ndarray]) -> Comparison:
    """The run's log against the twin's, frame by frame."""
    return compare_logs(reenactment.run.log, twin_columns)


# ---------------------------------------------------------------- running it

OUTPUTS = ("leader_path.csv", "compare.csv", "compare.png", "reenact.json", "reenact.mp4", "index.html")
"""The files ``reenact`` writes beside the twin's run folder ``twin/``; a rerun clears them first."""
TWIN_DIR = "twin"


def run_config(reenactment: Reenactment, *, save_frames: bool, controller: Optional[str] = None) -> RunConfig:
    """The closed-loop run of a re-enactment: its scenario, captured at the logged times (``controller``:
    a ``module:factory`` or ``file.py:factory`` instead of the built-in Follower)."""
    return RunConfig(reenactment.scenario, reenactment.params, reenactment.camera, reenactment.seed,
                     save_frames=save_frames, chassis=reenactment.physics,
                     frame_times_s=reenactment.frame_times_s, controller=controller)


def summary(reenactment: Reenactment, compared: Comparison) -> dict:
    """``reenact.json``: what was re-enacted, how, and the comparison's numbers."""
    numbers = compared.summary()
    real_blind, twin_blind = compared.real_blind, compared.twin_blind
    return {
        "run": str(reenactment.run.path),
        "params": reenactment.params_source,
        "kalman": reenactment.params.tracker.enabled,
        "physics": "model" if reenactment.physics is None else "[twin] table",
        "seed": reenactment.seed,
        "leader_path": reenactment.path_source,
        "range_scale": None if reenactment.range_scale is None else reenactment.range_scale.scale,
        "range_scale_source": None if reenactment.range_scale is None else reenactment.range_scale.source,
        "range_scale_frames": None if reenactment.range_scale is None else reenactment.range_scale.frames,
        "sheet_raised_s": [list(span) for span in reenactment.scenario.sheet_raised_s],
        "ball_too_small_s": [list(span) for span in getattr(reenactment.scenario, "ball_too_small_s", ())],
        "pair_lag_s": reenactment.camera.pair_lag_s,
        "sheet_speed_mps": reenactment.scenario.sheet_speed_mps,
        "sheet_speed_source": reenactment.sheet_speed_source,
        **(reenactment.sheet_fit.summary() if reenactment.sheet_fit is not None else {}),
        **numbers,
        "first_blind_start_difference_s": (twin_blind[0][0] - real_blind[0][0] if real_blind and twin_blind else None),
        "first_blind_length_difference_s": ((twin_blind[0][1] - twin_blind[0][0])
                                            - (real_blind[0][1] - real_blind[0][0])
                                            if real_blind and twin_blind else None),
    }


def reenact(run_dir: str | Path, out_dir: str | Path, *, params_file: Optional[str] = None,
            preset_name: Optional[str] = None, leader_path_csv: Optional[str] = None, seed: Optional[int] = None,
            range_scale_given: Optional[float] = None, video: bool = False, progress: bool = False,
            controller: Optional[str] = None, sheet_speed: SheetSpeed = "auto", pair_lag_s: Optional[float] = None
            ) -> tuple[Reenactment, Comparison]:
    """Re-enact ``run_dir`` into ``out_dir``: the twin's run in ``out_dir/twin``, the comparison beside it
    (the sheet's speed: ``with_sheet_speed``; the pair lag: ``prepare``)."""
    from controller.runfolder import RunFolder
    from twin.viz.page import PAGE_NAME, write_page
    from twin.viz.plots import save_figure

    reenactment, drive = prepare(run_dir, params_file=params_file, preset_name=preset_name,
                                 leader_path_csv=leader_path_csv, seed=seed, range_scale_given=range_scale_given,
                                 pair_lag_s=pair_lag_s)
    reenactment = with_sheet_speed(reenactment, sheet_speed, controller)
    out_dir = Path(out_dir)
    with RunFolder(out_dir, clears=OUTPUTS) as folder:
        result = run_and_write(run_config(reenactment, save_frames=video, controller=controller),
                               out_dir / TWIN_DIR, plot=True, progress=progress)
        compared = comparison(reenactment, result.columns)
        reenactment.scenario.leader_path.write_csv(folder.part(out_dir / "leader_path.csv"))
        compared.write_csv(folder.part(out_dir / "compare.csv"))
        save_figure(compare_figure(compared, reenactment.run.path.name, result.columns,
                                   reenactment.scenario.sheet_raised_s), folder.part(out_dir / "compare.png"))
        numbers = json_ready(summary(reenactment, compared))
        (folder.part(out_dir / "reenact.json")).write_text(json.dumps(numbers, indent=2) + "\n", encoding="utf-8")
        if video:
            write_video(reenactment, result, compared, folder.part(out_dir / "reenact.mp4"), drive)
        write_page(reenact_page(reenactment.run.path.name, numbers, video=video), folder.part(out_dir / PAGE_NAME))
        folder.commit()
    return reenactment, compared


def compare_figure(compared: Comparison, title: str, twin_columns: Optional[dict] = None,
                   sheet_raised_s: Sequence[tuple[float, float]] = ()):
    """``compare.png``: the recorded log against the twin's re-enactment, with ``twin.viz.plots``'s conventions:
    range and angle (the recorded car's blind spans shaded, the sheet a strip on top, the twin's filter in
    its 2-sigma band), the duties, and when each saw the ball (the video's timeline colours)."""
    from matplotlib.figure import Figure

    from twin.viz.plots import LOST_COLOR, SEEN_COLOR, SHEET_COLOR, draw_estimate, legend_below, shade_spans

    table, t = compared.table, compared.table["t_s"]
    fig = Figure(figsize=(9, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [3, 3, 2, 1]})
    for ax, column, kf, unit in ((axes[0], "range_m", "range_m", "range (m)"),
                                 (axes[1], "angle_deg", "angle_deg", "angle (deg)")):
        shade_spans(ax, compared.real_blind, "recorded car: no ball")
        shade_spans(ax, sheet_raised_s, "sheet raised (twin)", SHEET_COLOR, ymin=0.96)
        if twin_columns is not None:
            sigma = f"kf_sigma_{kf}"
            draw_estimate(ax, twin_columns["t_s"], twin_columns[f"kf_{kf}"], twin_columns[sigma],
                          steering=bool(np.asarray(twin_columns["kalman_on"], bool).any()), label="twin's filter")
        for which, style, color, label in (("real", "o", "k", "recorded (measured)"),
                                           ("twin", "x", "tab:orange", "twin (measured)")):
            seen = table[f"{which}_visible"]
            ax.plot(t[seen], table[f"{which}_{column}"][seen], style, ms=3.5, color=color, label=label)
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
    for column, color in (("duty_left", "tab:blue"), ("duty_right", "tab:red")):
        axes[2].plot(t, table[f"real_{column}"], "-", color=color, label=f"recorded {column}")
        axes[2].plot(t, table[f"twin_{column}"], "--", color=color, label=f"twin {column}")
    axes[2].set_ylabel("duty")
    axes[2].grid(True, alpha=0.3)
    for row, which in enumerate(("real", "twin")):
        seen = np.asarray(table[f"{which}_visible"], bool)
        edges = np.append(t, t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.1))
        for flag, color in ((True, SEEN_COLOR), (False, LOST_COLOR)):
            bars = [(edges[i], edges[i + 1] - edges[i]) for i in np.nonzero(seen == flag)[0]]
            axes[3].broken_barh(bars, (1 - row - 0.35, 0.7), color=color, lw=0)
    axes[3].set_yticks([1, 0], ["recorded", "twin"])
    axes[3].set_ylabel("ball seen")
    axes[3].set_xlabel("time (s)")
    axes[3].margins(x=0)
    legend_below(fig, [axes[0], axes[2]], columns=4)
    fig.suptitle(f"{title}: visibility agrees on {100 * compared.visibility_agreement:.0f} % of frames")
    return fig


def recorded_track(reenactment: Reenactment, drive: Optional[TwinDrive]):
    """The recorded follower on the twin's floor (a ``twin.viz.overhead.Track``): a twin-made run's own truth,
    else its logged duties driven open loop from the twin's start (``prepare``'s drive); None without either."""
    from twin.viz.compare_video import REAL_TRACK_COLOR
    from twin.viz.overhead import Track

    log, t = reenactment.run.log, np.asarray(reenactment.run.log["t_s"], float)
    if "follower_x_m" in log:
        return Track("recorded car (its truth)", t, log["follower_x_m"], log["follower_y_m"], REAL_TRACK_COLOR, 2,
                     fades=False)
    if drive is not None:
        return Track("recorded car (its duties, open loop)", t, drive.x_m, drive.y_m, REAL_TRACK_COLOR, 2, fades=False)
    return None


def write_video(reenactment: Reenactment, result: RunResult, compared: Comparison, path: Path,
                drive: Optional[TwinDrive] = None) -> None:
    """``reenact.mp4`` (``twin.viz.compare_video``): both followers on the floor, the recorded onboard frame and
    the twin's with their peaks and centroids, both logs."""
    from twin.viz.compare_video import ComparedRun, render_compare_video

    render_compare_video(ComparedRun(compared.table, result.columns, result.frames, result.masks,
                                     reenactment.run.camera, reenactment.params.perception,
                                     recorded_track(reenactment, drive), reenactment.params.perception.color), path)


def reenact_page(name: str, numbers: dict, *, video: bool):
    """``index.html`` of a re-enactment: its video, compare.png and the twin's range_angle.png, reenact.json's
    numbers, links to its files and to the twin's run folder."""
    from twin.viz.page import PAGE_NAME, folder_page

    return folder_page(
        f"re-enactment of {name}", f"the recorded run {numbers.get('run')} re-enacted in the twin, closed loop",
        video=("reenact.mp4", "left: both followers on the floor; right: the recorded camera and the twin's, and "
                              "both logs") if video else None,
        figures=[("compare.png", "the recorded log against the twin's"),
                 (f"{TWIN_DIR}/range_angle.png", "the twin's range and angle, with its truth")],
        tables=[("Numbers (reenact.json)", list(numbers.items()))],
        files=["compare.csv", "leader_path.csv", "reenact.json", f"{TWIN_DIR}/{PAGE_NAME}"])


# ---------------------------------------------------------------- the report's claims over seeds

CLAIM_COLUMNS = ("kalman", "seed", "found_again", "lost_once", "lost_at_end", "blind_s", "rms_range_error_m",
                 "mean_range_m")
"""``claims.csv``: one row per closed-loop run of the re-enacted scenario."""


def seed_runs(reenactment: Reenactment, seeds: int) -> list[dict]:
    """The re-enacted scenario with the filter on and off, ``seeds`` runs each, on the camera's own clock.

    Unlike ``reenact``, which captures at the logged times, each run draws its frame times (the log's
    median rate, the camera's jitter) and its sensor noise from its seed, so the runs differ as
    repeated drives would (Section VI's claims, counted).
    """
    from twin.run_outcomes import outcomes

    if not 1 <= seeds <= MAX_SEED_RUNS:
        raise ValueError(f"--seeds: must be in 1-{MAX_SEED_RUNS}, got {seeds}")
    t_s = np.asarray(reenactment.frame_times_s)
    camera = replace(reenactment.camera, rate_hz=float(1.0 / np.median(np.diff(t_s))))
    rows = []
    for kalman in (True, False):
        params = reenactment.params.with_kalman(kalman)
        for seed in range(seeds):
            result = run(RunConfig(reenactment.scenario, params, camera, seed, chassis=reenactment.physics))
            happened = outcomes(result.columns)
            rows.append({"kalman": kalman, "seed": seed, **{k: happened[k] for k in ("found_again", "lost_once",
                                                                                      "blind_s")},
                         **{k: result.summary[k] for k in ("lost_at_end", "rms_range_error_m", "mean_range_m")}})
    return rows


def claims_text(rows: list[dict]) -> list[str]:
    """The claims' lines: found again (Wilson 95 %) and the range error against r_d (bootstrap 95 %)."""
    from twin.sweep.aggregate import bootstrap_mean, newcombe, wilson

    lines, found = [], {}
    for kalman in (True, False):
        mine = [r for r in rows if r["kalman"] == kalman]
        lost = [r for r in mine if r["lost_once"]]
        found[kalman] = wilson(sum(r["found_again"] for r in lost), len(lost))
        error = bootstrap_mean([r["rms_range_error_m"] for r in mine])
        lines.append(f"filter {'on ' if kalman else 'off'}: lost the truck in {len(lost)} of {len(mine)} runs, "
                     f"found it again in {found[kalman].text('.2f')} of those; rms range error against r_d "
                     f"{error.text('.3f')} m")
    lines.append(f"found again, filter on minus off: {newcombe(found[True], found[False]).text('+.2f')}")
    return lines
