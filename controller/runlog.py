"""Recorded run folders: ``frames.npz`` + ``telemetry.csv``, from the real 2019 car or the twin.

The 2019 car's log has its own column names and stand-ins for missing values
(``inf``/``nan`` with the filter on, zeros with it off); ``load_run`` maps it onto
this project's telemetry columns so that both kinds of run compare the same way.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from controller.runfolder import check_complete
from controller.telemetry import read_telemetry

LOG2019_COLUMNS = {
    "time_s": "t_s",
    "leader_visible": "visible",
    "left_duty": "duty_left",
    "right_duty": "duty_right",
    "kalman_range_m": "kf_range_m",
    "kalman_angle_deg": "kf_angle_deg",
    "area_pix": "area_px",
    "range_m": "range_m",
    "angle_deg": "angle_deg",
    "speed": "throttle_duty",
    "coasting": "coasting",
    "frame": "frame",
}
"""The 2019 car's column -> this project's column."""

DEFAULT_FRAME_SHAPE = (60, 80)


@dataclass(frozen=True)
class RecordedRun:
    """A run folder in memory."""

    path: Path
    log: dict[str, np.ndarray]
    """The recorded telemetry in this project's column names."""
    camera: Optional[np.ndarray]
    """(N, H, W, 3) uint8 RGB frames, or None when the folder has no frames.npz."""
    mask: Optional[np.ndarray]
    """(N, H, W) bool masks the car computed, when recorded."""
    is_2019_log: bool

    @property
    def n_frames(self) -> int:
        return len(self.log["t_s"])

    @property
    def frame_shape(self) -> tuple[int, int]:
        """(H, W) of the camera frames."""
        return DEFAULT_FRAME_SHAPE if self.camera is None else tuple(self.camera.shape[1:3])


def load_run(run_dir: str | Path) -> RecordedRun:
    """Read a run folder; raises ``ValueError`` with the reason when it is not one."""
    path = Path(run_dir)
    check_complete(path)
    csv_path = path / "telemetry.csv"
    if not csv_path.is_file():
        raise ValueError(f"{path}: no telemetry.csv (a run folder holds frames.npz and telemetry.csv)")
    columns = read_telemetry(csv_path)
    is_2019 = "time_s" in columns and "leader_visible" in columns
    log = ({ours: columns[theirs] for theirs, ours in LOG2019_COLUMNS.items() if theirs in columns}
           if is_2019 else columns)
    for needed in ("t_s", "visible", "duty_left", "duty_right"):
        if needed not in log:
            raise ValueError(f"{csv_path}: missing column {needed!r}")
    if is_2019:
        log["visible"] = np.array([str(v).strip().lower() in ("true", "1") for v in log["visible"]])
    camera = mask = None
    npz_path = path / "frames.npz"
    if npz_path.is_file():
        try:
            with np.load(npz_path) as npz:
                camera = npz["camera"]
                mask = npz["mask"].astype(bool) if "mask" in npz.files else None
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
            raise ValueError(f"{npz_path}: unreadable ({err})") from None
        if camera.ndim != 4 or camera.shape[-1] != 3 or camera.dtype != np.uint8:
            raise ValueError(f"{npz_path}: 'camera' must be (N, H, W, 3) uint8, got {camera.shape} {camera.dtype}")
        if len(camera) != len(log["t_s"]):
            raise ValueError(f"{path}: {len(camera)} frames but {len(log['t_s'])} telemetry rows")
    return RecordedRun(path, log, camera, mask, is_2019)
