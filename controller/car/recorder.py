"""A drive's run folder: ``telemetry.csv``, ``params.toml`` and, optionally, the frames,
as ``controller.replay`` reads them.

Crash safety: the CSV is flushed every row (``TelemetryWriter``). Frames are appended
raw to ``frames.u8`` (their shape in ``frames.json``) and flushed *before* their row, so
the file always holds at least as many whole frames as the CSV has rows. ``close``
assembles ``frames.npz`` (``controller.runlog.write_frames``: ``camera`` (N, H, W, 3)
uint8, ``frame`` (N,) int, aligned with the CSV) and removes the raw file; after a crash
``assemble_frames`` (the ``follower-car recover DIR`` command) does the same from what
reached the disk, so a crash loses at most the frame in flight. Flushing hands the data
to the kernel, which survives the process dying; a power cut can still lose what the
kernel had not yet written (a few seconds on ext4).

Recovery never deletes raw data it cannot turn into ``frames.npz`` (a missing or broken
``frames.json``, a telemetry file it cannot read): it says what is wrong and leaves the
files. It touches only regular files: a symlink, FIFO or device under one of the run
folder's names is refused, never followed.
"""
from __future__ import annotations

import json
import logging
import os
import stat
import time
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from controller.params import Params, save_params
from controller.regularfile import open_regular
from controller.runfolder import part_path
from controller.runlog import CSV_NAME, MAX_FRAME_SIDE_PX, NPZ_NAME, PARAMS_NAME, write_frames
from controller.telemetry import TelemetryRecord, TelemetryWriter, parse_telemetry

RAW_NAME, SHAPE_NAME = "frames.u8", "frames.json"

log = logging.getLogger("controller.car")


def new_run_dir(template: str | Path, now: Optional[time.struct_time] = None) -> Path:
    """Create the folder for a new run: ``template`` through ``strftime``, then ``-2``, ``-3``... if taken.

    A recorded run is never overwritten.
    """
    base = Path(time.strftime(str(template), now or time.localtime()))
    path, n = base, 1
    while path.exists() and any(path.iterdir()):
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    path.mkdir(parents=True, exist_ok=True)
    return path


class RunRecorder:
    """Writes one drive (one start of the controller) into ``run_dir``."""

    def __init__(self, run_dir: str | Path, *, save_frames: bool, params: Optional[Params] = None) -> None:
        """``params``: the follower's effective params, written to ``params.toml`` for replay."""
        self.run_dir = Path(run_dir)
        if params is not None:
            save_params(params, self.run_dir / PARAMS_NAME)
        self._telemetry = TelemetryWriter(self.run_dir / CSV_NAME)
        self._raw = open(self.run_dir / RAW_NAME, "wb") if save_frames else None
        self._shape: Optional[tuple[int, ...]] = None
        self._rows = 0

    def write(self, rgb: np.ndarray, record: TelemetryRecord, extra: Optional[Mapping[str, Any]] = None) -> None:
        """The frame (when saving frames), then its telemetry row; both flushed. ``extra``: a controller's
        own columns (``controller.interface.Command.columns``), the same names every row; the first row's
        start the header anew."""
        if self._raw is not None:
            if self._shape is None:
                self._shape = rgb.shape
                (self.run_dir / SHAPE_NAME).write_text(json.dumps({"shape": list(rgb.shape)}), encoding="utf-8")
            elif rgb.shape != self._shape:
                raise ValueError(f"frame shape changed from {self._shape} to {rgb.shape}")
            self._raw.write(np.ascontiguousarray(rgb, dtype=np.uint8).tobytes())
            self._raw.flush()
        if extra and not self._rows:
            self._telemetry.close()
            self._telemetry = TelemetryWriter(self.run_dir / CSV_NAME, tuple(extra))
        self._telemetry.write(record, extra)
        self._rows += 1

    def close(self) -> None:
        """Close the CSV and assemble ``frames.npz`` (a drive without frames leaves no frame files)."""
        self._telemetry.close()
        if self._raw is not None and not self._raw.closed:
            self._raw.close()
            if self._shape is None:
                (self.run_dir / RAW_NAME).unlink()  # empty: no frame was written
            else:
                assemble_frames(self.run_dir)


def _open_regular(path: Path, flags: int) -> int:
    """A descriptor of the run folder's regular file ``path``, a symlink not followed (``open_regular``)."""
    return open_regular(path, flags, what="run folder", expected="one of the run folder's regular files",
                        follow_symlinks=False)


def _check_regular(run_dir: Path, names: tuple[str, ...]) -> None:
    """``ValueError`` when one of ``names`` exists in ``run_dir`` as anything but a regular file."""
    for name in names:
        path = run_dir / name
        if os.path.lexists(path) and not stat.S_ISREG(os.lstat(path).st_mode):
            kind = "a symlink" if path.is_symlink() else "not a regular file"
            raise ValueError(f"{path}: {kind}; a run folder holds only regular files, refusing to touch it")


def _frame_shape(shape_path: Path) -> tuple[int, int, int]:
    """The (H, W, 3) of ``frames.json``; ``ValueError`` naming the file when it is not one."""
    with os.fdopen(_open_regular(shape_path, os.O_RDONLY), encoding="utf-8") as f:
        try:
            shape = json.load(f)["shape"]
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"{shape_path}: not a frames.json ({type(err).__name__}: {err}); "
                             f"expected {{\"shape\": [H, W, 3]}}") from None
    if (not isinstance(shape, list) or len(shape) != 3 or shape[2] != 3
            or not all(type(side) is int and 1 <= side <= MAX_FRAME_SIDE_PX for side in shape)):
        raise ValueError(f"{shape_path}: shape must be [H, W, 3] with 1 <= H, W <= {MAX_FRAME_SIDE_PX}, got {shape!r}")
    return tuple(shape)


def _complete_rows(csv_path: Path) -> dict[str, np.ndarray]:
    """The telemetry columns; a last line cut short by a crash is removed from the file."""
    with os.fdopen(_open_regular(csv_path, os.O_RDONLY), encoding="utf-8", newline="") as f:
        try:
            text = f.read()
        except UnicodeDecodeError:
            raise ValueError(f"{csv_path}: not UTF-8 text; expected a telemetry CSV") from None
    complete = text[: text.rfind("\n") + 1]
    columns = parse_telemetry(complete, str(csv_path))
    if "frame" not in columns:
        raise ValueError(f"{csv_path}: no 'frame' column; is it this project's telemetry?")
    if complete != text:
        log.warning("%s: dropping a last line cut short: %r", csv_path, text[len(complete):][:200])
        fd = _open_regular(csv_path, os.O_WRONLY)
        try:
            os.ftruncate(fd, len(complete.encode("utf-8")))
        finally:
            os.close(fd)
    return columns


def assemble_frames(run_dir: str | Path) -> int:
    """Turn ``frames.u8`` into ``frames.npz`` aligned with ``telemetry.csv``; the number of frames.

    A partial frame at the end of the raw file, a whole frame without its row, and a partial
    last line of the CSV are dropped. Anything else wrong raises ``ValueError`` and leaves
    every file as it was: no raw frames, an empty raw file, a missing or broken
    ``frames.json``, an unreadable CSV, or a name that is not a regular file.
    """
    run_dir = Path(run_dir)
    raw_path, shape_path = run_dir / RAW_NAME, run_dir / SHAPE_NAME
    _check_regular(run_dir, (RAW_NAME, SHAPE_NAME, CSV_NAME, NPZ_NAME, part_path(run_dir / NPZ_NAME).name))
    if not raw_path.exists():
        raise ValueError(f"{run_dir}: no {RAW_NAME} to assemble")
    raw_bytes = raw_path.stat().st_size
    if not shape_path.exists():
        what = "is empty: no frame was recorded" if raw_bytes == 0 else (
            f"holds {raw_bytes} bytes but {SHAPE_NAME} (the frames' shape) is missing, so they cannot "
            "be cut into frames")
        raise ValueError(f"{raw_path}: {what}; the files are left as they are")
    shape = _frame_shape(shape_path)
    frame_col = _complete_rows(run_dir / CSV_NAME)["frame"]
    n_raw = raw_bytes // int(np.prod(shape))
    n = min(n_raw, len(frame_col))
    if n < len(frame_col):
        log.warning("%s: %d telemetry rows but only %d whole frames; frames.npz has %d",
                    run_dir, len(frame_col), n_raw, n)
    with os.fdopen(_open_regular(raw_path, os.O_RDONLY), "rb") as raw:
        camera = (np.memmap(raw, dtype=np.uint8, mode="r", shape=(n, *shape)) if n
                  else np.zeros((0, *shape), np.uint8))
        write_frames(run_dir / NPZ_NAME, camera, frame_col[:n])
        del camera
    raw_path.unlink()
    shape_path.unlink()
    return n
