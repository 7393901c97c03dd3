"""Run the whole controller over a recorded run and say how far it is from the recorded log.

``follower-replay RUN_DIR`` (``cli.replay``) prints ``format_comparison(compare(replay(...)))``.
Without ``--from-log`` every frame of ``frames.npz`` goes through ``Follower.step``
(detection, filter, law), one frame in memory at a time. With it, the log's own
measurements (visible, range_m, angle_deg, area_px, t_s) feed the filter and the law, to
check those in isolation, and no frame is read. The params are the run's own
``params.toml`` when the folder has one, else ``DEFAULT_PRESET``; ``--preset`` or
``--params`` (on top of its own preset line, else of ``--preset``, else of ``DEFAULT_PRESET``:
``controller.params_choice``) override both.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np

from controller.follower import Follower
from controller.params import Params
from controller.perception import Detection, measurement, not_visible
from controller.runlog import RecordedRun
from controller.telemetry import TelemetryRecord, records_to_columns

DEFAULT_PRESET = "flown2019"
"""The params of a folder without ``params.toml``: the 2019 car's runs have none."""
COMPARED_COLUMNS = ("duty_left", "duty_right", "range_m", "angle_deg", "area_px", "kf_range_m", "kf_angle_deg")
MEASUREMENT_COLUMNS = frozenset({"range_m", "angle_deg", "area_px"})
FILTER_COLUMNS = frozenset({"kf_range_m", "kf_angle_deg"})


@dataclass(frozen=True)
class Replay:
    """The controller's telemetry over a recorded run, beside the run itself."""

    run: RecordedRun
    replayed: dict[str, np.ndarray]
    """This controller's telemetry columns, one row per recorded frame."""
    records: list[TelemetryRecord]
    mask_iou: Optional[np.ndarray]
    """(N,) IoU of this controller's mask with the recorded one, two empty masks counting as 1
    (None with ``from_log`` or without recorded masks)."""
    mask_either: Optional[np.ndarray]
    """(N,) bool: at least one of the two masks is non-empty."""
    kalman_on: bool


@dataclass(frozen=True)
class ColumnDiff:
    column: str
    rows: int
    max_abs: float
    median_abs: float


@dataclass(frozen=True)
class Comparison:
    """How far a replay is from the recorded log."""

    n_frames: int
    visibility_agreement: float
    """Fraction of frames where both call the ball visible or both call it not visible."""
    iou_median_all: Optional[float]
    """Median mask IoU over all frames, two empty masks counting as agreement (1)."""
    iou_median_either: Optional[float]
    """Median mask IoU over the frames where at least one mask is non-empty."""
    columns: tuple[ColumnDiff, ...]

    def column(self, name: str) -> ColumnDiff:
        return next(c for c in self.columns if c.column == name)


def log_detection(run: RecordedRun, i: int, params: Params) -> Detection:
    """The recorded measurement of frame ``i`` as a detection (range and angle as logged)."""
    log = run.log
    if not bool(log["visible"][i]):
        return not_visible()
    height, width = run.frame_shape
    p = params.perception
    angle_deg = float(log["angle_deg"][i])
    x_px = (angle_deg - p.beta0_deg) / p.alpha_x_deg_per_pct * width / 100.0
    d = measurement(int(log["area_px"][i]), x_px, 0.0, width, height, p)
    range_m = float(log["range_m"][i])
    return dataclasses.replace(d, visible=True, angle_deg=angle_deg, range_m=range_m,
                               range_sigma_m=p.range_sigma_frac * range_m)


def replay(run: RecordedRun, params: Params, *, kalman: Optional[bool] = None, from_log: bool = False) -> Replay:
    """Step a fresh ``Follower`` through every frame of ``run``, at the logged times.

    Frames and recorded masks are read one at a time, and the masks compared as they come,
    so memory does not grow with the frames (only with the telemetry rows).
    """
    if not from_log and run.camera is None:
        raise ValueError(f"{run.path}: no frames.npz to detect in (use --from-log)")
    compare_masks = not from_log and run.mask is not None
    follower = Follower(params, kalman=kalman, keep_mask=compare_masks)
    records: list[TelemetryRecord] = []
    ious, either = [], []
    for i, t_s in enumerate(run.log["t_s"]):
        if from_log:
            cmd = follower.step_detection(log_detection(run, i, params), float(t_s))
        else:
            cmd = follower.step(run.camera[i], float(t_s))
        if compare_masks:
            ours, theirs = cmd.detection.mask, run.mask[i]
            ious.append(_iou(ours, theirs))
            either.append(bool(ours.any() or theirs.any()))
        records.append(cmd.record)
    return Replay(run, records_to_columns(records), records,
                  np.array(ious) if compare_masks else None, np.array(either, bool) if compare_masks else None,
                  follower.kalman_on)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return 1.0 if union == 0 else np.count_nonzero(a & b) / union


def _rows_for(column: str, rp: Replay, both_visible: np.ndarray) -> np.ndarray:
    log_visible = rp.run.log["visible"]
    if column in MEASUREMENT_COLUMNS:
        return both_visible
    if column in FILTER_COLUMNS and not rp.kalman_on:
        return log_visible & rp.replayed["visible"]
    return np.ones_like(log_visible)


def compare(rp: Replay) -> Comparison:
    """Visibility agreement, mask IoU and per-column differences against the log."""
    log, ours = rp.run.log, rp.replayed
    agree = log["visible"] == ours["visible"]
    both = log["visible"] & ours["visible"]
    iou_all = iou_either = None
    if rp.mask_iou is not None and len(rp.mask_iou):
        iou_all = float(np.median(rp.mask_iou))
        iou_either = float(np.median(rp.mask_iou[rp.mask_either])) if rp.mask_either.any() else None
    diffs = []
    for column in COMPARED_COLUMNS:
        if column not in log:
            continue
        rows = _rows_for(column, rp, both)
        d = np.abs(log[column][rows].astype(float) - ours[column][rows].astype(float))
        diffs.append(ColumnDiff(column, int(rows.sum()),
                                float(d.max()) if d.size else 0.0, float(np.median(d)) if d.size else 0.0))
    return Comparison(len(agree), float(agree.mean()), iou_all, iou_either, tuple(diffs))


def format_comparison(c: Comparison) -> str:
    """The printed report of ``compare``."""
    lines = [f"frames: {c.n_frames}",
             f"visibility agreement: {100 * c.visibility_agreement:.1f} % "
             f"({round(c.visibility_agreement * c.n_frames)}/{c.n_frames})"]
    if c.iou_median_all is not None:
        either = "n/a" if c.iou_median_either is None else f"{c.iou_median_either:.3f}"
        lines.append(f"mask IoU median: {c.iou_median_all:.3f} over all frames (two empty masks = 1), "
                     f"{either} over frames where either mask is non-empty")
    lines.append(f"{'column':<14}{'rows':>6}{'max |diff|':>13}{'median |diff|':>15}")
    lines += [f"{d.column:<14}{d.rows:>6}{d.max_abs:>13.4f}{d.median_abs:>15.4f}" for d in c.columns]
    return "\n".join(lines)
