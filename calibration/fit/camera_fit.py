"""Camera constants of Eq. 13-14 from images of the ball at measured ranges and angles.

A folder holds the images (PNG or JPEG, any size) and ``labels.csv`` with the columns
``file, range_m, angle_deg``; a ``file`` of ``frames.npz#N`` is frame N of a run the car recorded
in that folder (``follower-car run --save-frames``). Each image goes through the controller's ``detect``; then
alpha_x and beta_0 are the least-squares line angle = alpha_x (100 x / Nx) + beta_0
(Eq. 13), and the range constant c is Eq. 14 fitted in logs, log r = log c - log(A%) / 2:
c = exp(mean(log(r sqrt(A)))), the geometric mean of r sqrt(A). Each image's relative range
error weighs the same; least squares in metres would lean on the far images (at 1.5 m a 10 %
error is five times that at 0.3 m), where the controller does not regulate.
"""
from __future__ import annotations

import csv
import functools
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np

from controller.params import PerceptionParams
from controller.perception import detect

LABEL_COLUMNS = ("file", "range_m", "angle_deg")
NAMED_SKIPS = 3
"""How many of the images without a ball an error names."""


@dataclass(frozen=True)
class BallSighting:
    """One labelled image, measured."""

    file: str
    range_m: float
    angle_deg: float
    x_pct: float
    """100 x / Nx of the detected ball."""
    area_pct: float


@dataclass(frozen=True)
class CameraFit:
    alpha_x_deg_per_pct: float
    beta0_deg: float
    range_const_m: float
    angle_rms_deg: float
    """RMS residual of Eq. 13 over the images."""
    range_rms_m: float
    """RMS residual of Eq. 14 over the images."""
    used: int
    skipped: tuple[str, ...]
    """Images where the ball was not detected."""


def fit_camera(sightings: Sequence[BallSighting]) -> tuple[float, float, float, float, float]:
    """(alpha_x, beta_0, c, angle RMS, range RMS) from sightings; needs two distinct columns."""
    x = np.array([s.x_pct for s in sightings])
    angle = np.array([s.angle_deg for s in sightings])
    r = np.array([s.range_m for s in sightings])
    area = np.array([s.area_pct for s in sightings])
    if len(sightings) < 2 or np.ptp(x) == 0:
        raise ValueError("need the ball at two or more different image columns to fit Eq. 13")
    design = np.column_stack([x, np.ones_like(x)])
    (alpha_x, beta0), *_ = np.linalg.lstsq(design, angle, rcond=None)
    c = float(np.exp(np.mean(np.log(r) + 0.5 * np.log(area))))
    angle_rms = float(np.sqrt(np.mean((design @ [alpha_x, beta0] - angle) ** 2)))
    range_rms = float(np.sqrt(np.mean((c / np.sqrt(area) - r) ** 2)))
    return float(alpha_x), float(beta0), c, angle_rms, range_rms


def read_labels(folder: Path) -> list[tuple[str, float, float]]:
    """(file, range_m, angle_deg) rows of ``folder/labels.csv``."""
    path = folder / "labels.csv"
    if not folder.is_dir():
        raise ValueError(f"{folder}: no such folder (expected one with the images and labels.csv)")
    if not path.is_file():
        raise ValueError(f"{folder}: no labels.csv (columns {', '.join(LABEL_COLUMNS)})")
    try:
        text = path.read_bytes().decode("utf-8-sig")  # a spreadsheet's "CSV UTF-8" starts with a BOM
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text; expected a CSV with columns {', '.join(LABEL_COLUMNS)}") from None
    reader = csv.reader(io.StringIO(text, newline=""), skipinitialspace=True)  # "file, range_m, angle_deg" too
    header = next(reader, [])
    missing = set(LABEL_COLUMNS) - set(header)
    if missing:
        raise ValueError(f"{path}: missing column(s) {sorted(missing)}")
    rows = []
    for cells in reader:
        if not cells:
            continue
        where = f"{path} line {reader.line_num}"
        if len(cells) != len(header):
            raise ValueError(f"{where}: {len(cells)} cell(s), expected {len(header)} ({', '.join(header)})")
        row = dict(zip(header, cells))
        try:
            r, a = float(row["range_m"]), float(row["angle_deg"])
        except ValueError:
            raise ValueError(f"{where}: range_m and angle_deg must be numbers") from None
        if not (math.isfinite(r) and r > 0 and math.isfinite(a)):
            raise ValueError(f"{where}: range_m must be > 0 and angle_deg finite")
        rows.append((row["file"], r, a))
    if not rows:
        raise ValueError(f"{path}: lists no images")
    return rows


def write_labelled(folder: str | Path, frames: Iterable[tuple[str, np.ndarray, float, float]]) -> Path:
    """Write (name, RGB frame, range_m, angle_deg) as PNG images and ``labels.csv``: the folder format above."""
    import cv2

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "labels.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["file", "range_m", "angle_deg"])
        for name, frame, range_m, angle_deg in frames:
            cv2.imwrite(str(folder / name), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
            writer.writerow([name, repr(range_m), repr(angle_deg)])
    return folder


def _read_rgb(path: Path) -> np.ndarray:
    """An image file, or ``frames.npz#N``: frame N of a recorded run (``follower-car run --save-frames``)."""
    import cv2

    npz_name, hash_sign, index = path.name.rpartition("#")
    if hash_sign and npz_name.endswith(".npz"):
        return _recorded_frame(path.with_name(npz_name), index)
    if not path.is_file():
        raise ValueError(f"{path}: no such image (listed in labels.csv)")
    bgr = cv2.imdecode(np.fromfile(path, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"{path}: not a readable image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _recorded_frame(npz_path: Path, index: str) -> np.ndarray:
    camera = _recorded_camera(npz_path)
    if not (index.isascii() and index.isdigit()) or int(index) >= len(camera):
        raise ValueError(f"{npz_path}#{index}: no such frame (the run has frames 0-{len(camera) - 1})")
    return camera[int(index)]


@functools.lru_cache(maxsize=4)
def _recorded_camera(npz_path: Path) -> np.ndarray:
    """The RGB frames of the run whose ``frames.npz`` this is, read once."""
    from controller.runlog import load_run

    if npz_path.name != "frames.npz" or not npz_path.is_file():
        raise ValueError(f"{npz_path}: no such recorded run (labels.csv may name a run's frames.npz#N)")
    return load_run(npz_path.parent).camera


def sight(name: str, frame: np.ndarray, range_m: float, angle_deg: float,
          perception: PerceptionParams) -> Optional[BallSighting]:
    """The ball as the controller's ``detect`` finds it in one labelled frame (None: not visible)."""
    d = detect(frame, perception)
    if not d.visible:
        return None
    return BallSighting(name, range_m, angle_deg, 100.0 * d.x_px / frame.shape[1], d.area_pct)


def fit_labelled(frames: Iterable[tuple[str, np.ndarray, float, float]], perception: PerceptionParams,
                 *, source: str = "labelled frames") -> CameraFit:
    """Eq. 13-14 from (name, RGB frame, range_m, angle_deg) of the ball at known places.

    ``source`` names the frames (a folder) in the error raised when the ball is seen in fewer than two.
    """
    sightings, skipped = [], []
    for name, frame, range_m, angle_deg in frames:
        found = sight(name, frame, range_m, angle_deg, perception)
        if found is None:
            skipped.append(name)
        else:
            sightings.append(found)
    if len(sightings) < 2 and skipped:
        names = ", ".join(skipped[:NAMED_SKIPS]) + (", ..." if len(skipped) > NAMED_SKIPS else "")
        raise ValueError(f"{source}: the ball was not detected in {len(skipped)} of {len(skipped) + len(sightings)} "
                         f"images ({names}); Eq. 13 needs it in two or more (check the perception settings)")
    try:
        alpha_x, beta0, c, angle_rms, range_rms = fit_camera(sightings)
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None
    return CameraFit(alpha_x, beta0, c, angle_rms, range_rms, len(sightings), tuple(skipped))


def fit_camera_folder(folder: str | Path, perception: PerceptionParams) -> CameraFit:
    """Detect the ball in every labelled image of ``folder`` and fit Eq. 13-14."""
    folder = Path(folder)
    return fit_labelled(((name, _read_rgb(folder / name), r, a) for name, r, a in read_labels(folder)), perception,
                        source=str(folder))
