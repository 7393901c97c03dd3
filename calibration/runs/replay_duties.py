"""Replay a run's duties on the twin, open loop, and hold its yaw rate against the run's frames.

The twin's follower starts at rest when the log's clock reads 0 and gets each logged frame's
duties at the frame's logged time plus the command latency (``TwinPhysics.set_command_latency``'s
queue, exact to the 2 ms step), as the car's motors did; the twin's camera renders a frame at every logged
time. ``calibration.runs.odometry`` reads the yaw rate from the run's own frames and from the
twin's, by the same estimator, and the twin's gyro gives its true rate. Nothing closes the
loop: the twin does not see a truck or steer, it only turns as the duties make it.

Outputs (``replay_duties``): ``replay.csv`` (one row per logged frame, ``FRAME_COLUMNS``),
``replay.png`` (the three yaw rates against time, the duties below) and ``by_duty.csv``
(``BIN_COLUMNS``: the frames whose rate window saw one duty pair, grouped by that pair).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from calibration.runs.odometry import OdometryConfig, YawTrack, estimate_yaw, window_rates
from controller.params import PerceptionParams
from controller.runlog import RecordedRun, load_run
from controller.telemetry import format_value
from twin.sim.chassis_params import ChassisParams, model_chassis
from twin.sim.onboard_camera import CameraConfig, OnboardCamera, paired_capture_times
from twin.sim.physics import Pose2D, TwinPhysics
from twin.sim.world import WorldOptions

START = Pose2D(-2.0, -1.6, 30.0)
"""Where the twin's follower starts: the room's south-west, facing north-east with about 4 m of
floor ahead, so that the 2019 runs' straight stretches and left turns stay off the walls."""
PARKED_TRUCK = Pose2D(-2.6, 2.1, 0.0)
"""The truck out of the way in a corner: the replay has no leader."""
DUTY_BIN = 0.1
"""Width of the duty bins of the table (the 2019 pivot's inner duty, 0.26-0.29, falls in one)."""
MIN_BIN_FRAMES = 10
"""Bins with fewer real frames than this are listed but not judged (the fidelity target's rule)."""
TOLERANCE_FRAC, TOLERANCE_DPS = 0.15, 5.0
"""The twin's yaw rate meets the run's within 15 % (or 5 deg/s near zero, the odometry's own resolution)."""


@dataclass
class TwinDrive:
    """The twin's follower under the logged duties: one entry per logged frame."""

    frames: np.ndarray
    """(N, H, W, 3) uint8 frames of the twin's onboard camera at the logged times (none without ``render``)."""
    yaw_deg: np.ndarray
    """True heading, unwrapped, counter-clockwise positive."""
    gyro_dps: np.ndarray
    """True yaw rate (the chassis gyro) at each frame."""
    x_m: np.ndarray
    y_m: np.ndarray
    camera_x_m: np.ndarray
    camera_y_m: np.ndarray
    """The onboard camera's position on the floor (ahead of the chassis origin)."""
    bumped: np.ndarray
    """The bumper touched the room at the frame."""
    capture_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    """When each frame was captured (its pose taken): its logged time, or earlier for the second of a pair."""


def drive_logged_duties(t_s: np.ndarray, duty_left: np.ndarray, duty_right: np.ndarray, *,
                        physics: Optional[ChassisParams] = None, camera: CameraConfig = CameraConfig(),
                        start: Pose2D = START, seed: int = 0, render: bool = True) -> TwinDrive:
    """Drive the twin from rest at t = 0 with each frame's duties from its time plus ``camera.latency_s``.

    Each frame is rendered, and its pose taken, at its capture time: its logged time, or earlier for the
    second frame of a pair (``camera.pair_lag_s``, ``paired_capture_times``; never before the previous
    frame's logged time). ``t_s`` must start at or after 0 and never go back. Without ``render`` the
    frames are left out (an empty array): the poses alone are wanted.
    """
    t_s = np.asarray(t_s, dtype=float)
    if len(t_s) == 0:
        raise ValueError("the run has no frames")
    if not np.all(np.isfinite(t_s)) or t_s[0] < 0 or np.any(np.diff(t_s) < 0):
        raise ValueError("t_s: the logged times must be finite, from 0 on, and never go back")
    duties = np.column_stack([duty_left, duty_right]).astype(float)
    if not np.all(np.isfinite(duties)) or duties.min() < 0.0 or duties.max() > 1.0:
        raise ValueError("duty_left/duty_right: every logged duty must be a number in [0, 1]")
    twin = TwinPhysics.from_world(WorldOptions(chassis=physics or model_chassis()))
    twin.reset()
    twin.place_leader(PARKED_TRUCK)
    twin.place_follower(start)
    twin.set_command_latency(camera.latency_s)
    onboard = OnboardCamera(twin.model.ptr, camera, np.random.default_rng(seed)) if render else None
    timestep_s = float(twin.model.opt.timestep)
    n = len(t_s)
    frames = np.empty((n if render else 0, camera.height_px, camera.width_px, 3), np.uint8)
    yaw, gyro, x, y, camera_x, camera_y = (np.empty(n) for _ in range(6))
    bumped = np.zeros(n, dtype=bool)
    capture_s = np.maximum(paired_capture_times(t_s, camera.pair_lag_s), np.r_[0.0, t_s[:-1]])
    step, previous_s = 0, 0.0
    try:
        for i, (t, captured) in enumerate(zip(t_s, capture_s)):
            step = _advance_to(twin, step, round(captured / timestep_s))
            twin.sync_kinematics()
            if onboard is not None:
                frames[i] = onboard.capture(twin.data.ptr, captured - previous_s)
            pose = twin.follower_pose()
            yaw[i], x[i], y[i] = pose.yaw_deg, pose.x_m, pose.y_m
            camera_x[i], camera_y[i] = twin.camera_position()[:2]
            gyro[i] = twin.follower_yaw_rate_dps()
            bumped[i] = twin.follower_bumped()
            step = _advance_to(twin, step, round(t / timestep_s))
            twin.set_duties(*duties[i])
            previous_s = captured
    finally:
        if onboard is not None:
            onboard.close()
    return TwinDrive(frames, np.rad2deg(np.unwrap(np.deg2rad(yaw))), gyro, x, y, camera_x, camera_y, bumped, capture_s)


TIE_S = 1e-6
"""A capture at its predecessor's time (the second of a pair after a logged interval no longer than the pair lag)
is keyed this much later where times must increase (a leader path's rows); the physics steps 2 ms."""


def increasing_times_s(times_s: np.ndarray) -> np.ndarray:
    """``times_s`` (never going back) with each time that equals its predecessor moved ``TIE_S`` after it."""
    times = np.array(times_s, dtype=float)
    for i in range(1, len(times)):
        times[i] = max(times[i], times[i - 1] + TIE_S)
    return times


def _advance_to(twin: TwinPhysics, step: int, target: int) -> int:
    twin.advance(target - step)
    return max(step, target)


FRAME_COLUMNS = ("frame", "t_s", "duty_left", "duty_right",
                 "real_yaw_rate_dps", "real_pair_ncc", "real_pair_consistent", "real_rate_span",
                 "twin_yaw_rate_dps", "twin_pair_ncc", "twin_pair_consistent", "twin_rate_span",
                 "twin_true_yaw_rate_dps", "twin_gyro_dps", "twin_yaw_deg", "twin_x_m", "twin_y_m", "twin_bumped")
"""``replay.csv``: one row per logged frame. ``*_yaw_rate_dps`` are the odometry's (NaN where unknown),
``twin_true_yaw_rate_dps`` the twin's true heading change over the same frames as its odometry's window
(the twin's odometry's span where it has one, else the real one's), ``twin_gyro_dps`` its gyro at the frame."""

BIN_COLUMNS = ("duty_left", "duty_right", "real_frames", "twin_frames", "duty_left_median", "duty_right_median",
               "real_median_dps", "twin_median_dps", "twin_true_median_dps", "rms_twin_minus_real_dps",
               "rms_true_minus_real_dps", "true_over_real", "judged", "within_true", "within_frames")
"""``by_duty.csv``: one row per duty pair (bin centres, ``DUTY_BIN`` wide) of the frames whose rate window was
driven by that pair only. ``real_frames``/``twin_frames``: frames with a rate from the run's/the twin's frames;
``rms_*``: over the frames where both rates exist; ``true_over_real`` = twin true median / real median.
``within_true`` (``within_frames``): the twin's true median (its odometry's median) meets the real one within
``TOLERANCE_FRAC`` or ``TOLERANCE_DPS``; ``judged`` bins have at least ``MIN_BIN_FRAMES`` real frames."""


@dataclass
class Replay:
    """A replayed run: the per-frame columns and the table by duty pair."""

    run: RecordedRun
    columns: dict[str, np.ndarray]
    bins: list[dict] = field(default_factory=list)
    real: Optional[YawTrack] = None
    twin: Optional[YawTrack] = None


def logged_inputs(run: RecordedRun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The run's frame times and duties as floats, refused with the column's name when not numbers."""
    values = []
    for name in ("t_s", "duty_left", "duty_right"):
        try:
            column = np.asarray(run.log[name], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{run.path / 'telemetry.csv'}: column {name!r} holds text, expected numbers") from None
        values.append(column)
    return tuple(values)


def logged_run(run_dir: str | Path, why: str) -> tuple[RecordedRun, np.ndarray, np.ndarray, np.ndarray]:
    """A run folder with frames and its logged inputs (``logged_inputs``); ``ValueError`` naming the folder
    when it has no frames.npz (``why`` says what the frames are for) or fewer than 3 frames."""
    run = load_run(run_dir)
    if run.camera is None:
        raise ValueError(f"{run.path}: no frames.npz; {why}")
    t_s, duty_left, duty_right = logged_inputs(run)
    if len(t_s) < 3:
        raise ValueError(f"{run.path}: {len(t_s)} frames; the odometry needs at least 3")
    return run, t_s, duty_left, duty_right


def replay_run(run_dir: str | Path, *, physics: Optional[ChassisParams] = None,
               perception: Optional[PerceptionParams] = None, camera: CameraConfig = CameraConfig(),
               start: Pose2D = START, seed: int = 0, odometry: OdometryConfig = OdometryConfig()) -> Replay:
    """Replay a run folder's duties on the twin; the odometry of both cameras, frame by frame and by duty pair."""
    run, t_s, duty_left, duty_right = logged_run(
        run_dir, "the replay reads the yaw rate from the run's own frames (twin runs: `twin run ... --save-frames`)")
    drive = drive_logged_duties(t_s, duty_left, duty_right, physics=physics, camera=camera, start=start, seed=seed)
    real = estimate_yaw(run.camera, t_s, perception, odometry)
    twin = estimate_yaw(drive.frames, t_s, perception, odometry)
    first = np.where(twin.rate_from >= 0, twin.rate_from, real.rate_from)
    last = np.where(twin.rate_from >= 0, twin.rate_to, real.rate_to)
    columns = {
        "frame": np.arange(len(t_s)), "t_s": t_s, "duty_left": duty_left, "duty_right": duty_right,
        "real_yaw_rate_dps": real.yaw_rate_dps, "real_pair_ncc": real.pair_ncc,
        "real_pair_consistent": real.pair_consistent, "real_rate_span": _span(real),
        "twin_yaw_rate_dps": twin.yaw_rate_dps, "twin_pair_ncc": twin.pair_ncc,
        "twin_pair_consistent": twin.pair_consistent, "twin_rate_span": _span(twin),
        "twin_true_yaw_rate_dps": window_rates(t_s, drive.yaw_deg, first, last),
        "twin_gyro_dps": drive.gyro_dps, "twin_yaw_deg": drive.yaw_deg, "twin_x_m": drive.x_m, "twin_y_m": drive.y_m,
        "twin_bumped": drive.bumped,
    }
    if "frame" in run.log:
        columns["frame"] = np.asarray(run.log["frame"])
    return Replay(run, columns, duty_bins(columns, first, last), real, twin)


def _span(track: YawTrack) -> np.ndarray:
    return np.where(track.rate_from >= 0, track.rate_to - track.rate_from, 0)


def _bin(duty: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(duty) / DUTY_BIN).astype(int)


def _rms(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values ** 2))) if len(values) else math.nan


def _median(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.median(values)) if len(values) else math.nan


def _within(twin_dps: float, real_dps: float) -> bool:
    return bool(abs(twin_dps - real_dps) <= max(TOLERANCE_FRAC * abs(real_dps), TOLERANCE_DPS))


def duty_bins(columns: dict[str, np.ndarray], first: np.ndarray, last: np.ndarray) -> list[dict]:
    """The table by duty pair: each frame whose window's motion was driven by one pair (the commands of the
    frames from one before its first to one before its last, which reach the motors a latency later)."""
    left, right = _bin(columns["duty_left"]), _bin(columns["duty_right"])
    groups: dict[tuple[int, int], list[int]] = {}
    for i in range(len(left)):
        lo, hi = first[i], last[i]
        if lo < 1:
            continue
        commands = range(lo - 1, hi)
        key = (left[lo - 1], right[lo - 1])
        if all((left[k], right[k]) == key for k in commands):
            groups.setdefault(key, []).append(i)
    rows = []
    for key in sorted(groups):
        idx = np.array(groups[key])
        real = columns["real_yaw_rate_dps"][idx]
        twin = columns["twin_yaw_rate_dps"][idx]
        true = columns["twin_true_yaw_rate_dps"][idx]
        real_median, twin_median, true_median = _median(real), _median(twin), _median(true)
        real_frames = int(np.isfinite(real).sum())
        judged = real_frames >= MIN_BIN_FRAMES
        rows.append({
            "duty_left": round(key[0] * DUTY_BIN, 3), "duty_right": round(key[1] * DUTY_BIN, 3),
            "real_frames": real_frames, "twin_frames": int(np.isfinite(twin).sum()),
            "duty_left_median": float(np.median(columns["duty_left"][idx])),
            "duty_right_median": float(np.median(columns["duty_right"][idx])),
            "real_median_dps": real_median, "twin_median_dps": twin_median, "twin_true_median_dps": true_median,
            "rms_twin_minus_real_dps": _rms(twin - real), "rms_true_minus_real_dps": _rms(true - real),
            "true_over_real": true_median / real_median if real_median else math.nan,
            "judged": judged,
            "within_true": judged and _within(true_median, real_median),
            "within_frames": judged and _within(twin_median, real_median),
        })
    return rows


def _write_csv(path: Path, names: tuple[str, ...], rows: list[list]) -> None:
    with open(path, "w", encoding="utf-8", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(names)
        writer.writerows([[format_value(v) for v in row] for row in rows])


def write_replay(replay: Replay, out_dir: str | Path) -> list[Path]:
    """``replay.csv``, ``by_duty.csv`` and ``replay.png`` in ``out_dir`` (made if missing); the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cols = replay.columns
    frames_csv, bins_csv, plot_png = out / "replay.csv", out / "by_duty.csv", out / "replay.png"
    _write_csv(frames_csv, FRAME_COLUMNS, [[cols[c][i] for c in FRAME_COLUMNS] for i in range(len(cols["t_s"]))])
    _write_csv(bins_csv, BIN_COLUMNS, [[row[c] for c in BIN_COLUMNS] for row in replay.bins])
    plot_replay(cols, replay.run.path.name, plot_png)
    return [frames_csv, bins_csv, plot_png]


def plot_replay(cols: dict[str, np.ndarray], title: str, path: Path) -> None:
    """The three yaw rates against time over the duties (matplotlib's object API: headless)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9, 6), constrained_layout=True)
    rates, duties = figure.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    t = cols["t_s"]
    rates.plot(t, cols["real_yaw_rate_dps"], "o-", ms=3, color="C3", label="real car, from its frames")
    rates.plot(t, cols["twin_yaw_rate_dps"], "s-", ms=3, color="C0", label="twin, from its frames")
    rates.plot(t, cols["twin_true_yaw_rate_dps"], "-", color="k", lw=1.2, label="twin, true (same windows)")
    rates.axhline(0.0, color="0.7", lw=0.8)
    rates.set_ylabel("yaw rate, deg/s (counter-clockwise +)")
    rates.set_title(f"{title}: logged duties replayed on the twin, open loop")
    rates.legend(loc="best", fontsize=8)
    duties.plot(t, cols["duty_left"], drawstyle="steps-post", label="duty left")
    duties.plot(t, cols["duty_right"], drawstyle="steps-post", label="duty right")
    duties.set_ylim(-0.05, 1.05)
    duties.set_xlabel("logged time, s")
    duties.set_ylabel("duty")
    duties.legend(loc="best", fontsize=8)
    figure.savefig(path, dpi=100)


PIVOT_INNER_MAX, PIVOT_OUTER_MIN = 0.3, 0.95
"""A pivot frame: one side's duty at most the first (far below Eq. 8's dead band), the other's at least the second."""


@dataclass(frozen=True)
class FrameFit:
    """The twin's yaw rate against the run's, frame by frame: RMS of the difference (deg/s) over the frames
    whose direct match with the frame before agrees with the run's solved yaw (``real_pair_consistent``)
    and has a rate, and over those of them that are pivot frames."""

    true_rms_dps: float
    """The twin's true heading change over the rate's window (``twin_true_yaw_rate_dps``) minus the run's."""
    frames_rms_dps: float
    """The twin's odometry (``twin_yaw_rate_dps``) minus the run's: the same estimator on both cameras."""
    true_pivot_rms_dps: float
    frames_pivot_rms_dps: float
    frames: int
    """Consistent frames with a rate from both the run and the twin's truth."""
    pivot_frames: int


def frame_fit(columns: dict[str, np.ndarray]) -> FrameFit:
    """Per-frame RMS of the twin's yaw rate against the run's, over all consistent frames and the pivot ones."""
    real = columns["real_yaw_rate_dps"]
    consistent = columns["real_pair_consistent"].astype(bool) & np.isfinite(real)
    low = np.minimum(columns["duty_left"], columns["duty_right"])
    high = np.maximum(columns["duty_left"], columns["duty_right"])
    pivot = consistent & (low <= PIVOT_INNER_MAX) & (high >= PIVOT_OUTER_MIN)
    true = columns["twin_true_yaw_rate_dps"] - real
    frames = columns["twin_yaw_rate_dps"] - real
    return FrameFit(_rms(true[consistent]), _rms(frames[consistent]), _rms(true[pivot]), _rms(frames[pivot]),
                    int(np.isfinite(true[consistent]).sum()), int(np.isfinite(true[pivot]).sum()))


def run_yaw_deg(replay: Replay) -> tuple[float, float, float]:
    """Heading change over the run: the twin's true one, its frames' and the run's frames' (each frame pair's
    solved yaw summed; pairs across a break of the odometry count 0, so the frames' sums are lower bounds)."""
    true = replay.columns["twin_yaw_deg"]
    return (float(true[-1] - true[0]), float(np.nansum(replay.twin.pair_yaw_deg)),
            float(np.nansum(replay.real.pair_yaw_deg)))


def format_frame_fit(fit: FrameFit, yaw_deg: tuple[float, float, float]) -> str:
    """The per-frame RMS and the run's yaw as two lines of text."""
    return (f"per frame, twin minus real over the run's {fit.frames} consistent frames ({fit.pivot_frames} pivot): "
            f"true heading RMS {fit.true_rms_dps:.1f} deg/s (pivot {fit.true_pivot_rms_dps:.1f}), "
            f"twin's frames {fit.frames_rms_dps:.1f} (pivot {fit.frames_pivot_rms_dps:.1f})\n"
            f"yaw over the run: twin {yaw_deg[0]:+.1f} deg (true), {yaw_deg[1]:+.1f} (its frames); "
            f"the run's frames {yaw_deg[2]:+.1f} (summed over matched pairs: a lower bound)")


def format_bins(rows: list[dict]) -> str:
    """The table by duty pair as text."""
    lines = ["duty L  duty R  real n  twin n   real   twin  twin true  rms(twin-real)  true/real  within",
             "                          (medians, deg/s)                                            "]
    for r in rows:
        verdict = ("yes" if r["within_true"] else "no") if r["judged"] else "-"
        lines.append(f"{r['duty_left_median']:6.2f}  {r['duty_right_median']:6.2f}  {r['real_frames']:6d}  "
                     f"{r['twin_frames']:6d}  {r['real_median_dps']:+6.1f} {r['twin_median_dps']:+6.1f}  "
                     f"{r['twin_true_median_dps']:+9.1f}  {r['rms_twin_minus_real_dps']:14.1f}  "
                     f"{r['true_over_real']:9.2f}  {verdict}")
    return "\n".join(lines)


def bins_verdict(bins: list[dict]) -> str:
    """The fidelity target's line: how many judged bins the twin's true median meets."""
    judged = [b for b in bins if b["judged"]]
    if not judged:
        return f"target: no duty bin with >= {MIN_BIN_FRAMES} real frames: not judged"
    met = sum(b["within_true"] for b in judged)
    return (f"target: {met} of {len(judged)} duty bins with >= {MIN_BIN_FRAMES} real frames within "
            f"{100 * TOLERANCE_FRAC:g} % (or {TOLERANCE_DPS:g} deg/s) of the real car's median"
            + (": met" if met == len(judged) else ": NOT met"))
