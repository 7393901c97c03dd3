"""Run folders, from the real 2019 car, ``follower-car`` or the twin: THE reader and the frames' writer.

A run folder holds ``telemetry.csv`` (one row per camera frame: this project's columns, or
the 2019 car's log) and, optionally, ``frames.npz``, a zip of ``.npy`` arrays aligned with
the rows (stored or deflate-compressed, both read):

- ``camera`` (N, H, W, 3) uint8 RGB, N = the CSV's rows, 1 <= H, W <= ``MAX_FRAME_SIDE_PX``;
- ``mask`` (N, H, W) bool, optional: the target mask the car (or the twin) computed;
- ``frame`` (N,) integer, optional: the frame counter of each row.

``params.toml``, optional, holds the params the run was driven with
(``controller.params.dumps_params``); ``controller.replay`` uses them.

Frames are never loaded as a whole: ``FrameStack`` reads one frame at a time from the
zip member, so a run of any length replays in the memory of a few frames, and a run read
without its frames (``controller.replay --from-log``) reads only the arrays' headers.
Every header is checked against the bytes the zip really holds before anything is read,
so a corrupt or forged ``frames.npz`` is refused with a ``ValueError`` naming the file.

The 2019 car's log has its own column names and stand-ins for missing values
(``inf``/``nan`` with the filter on, zeros with it off); ``load_run`` maps it onto
this project's telemetry columns so that both kinds of run compare the same way.
"""
from __future__ import annotations

import math
import os
import struct
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

import numpy as np

from controller.frame_size import FRAME_SHAPE
from controller.runfolder import check_complete, part_path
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

CSV_NAME, NPZ_NAME, PARAMS_NAME = "telemetry.csv", "frames.npz", "params.toml"
MAX_FRAME_SIDE_PX = 4096
"""Largest frame height or width a run folder may hold (the car's camera gives ``controller.frame_size``'s 80x60)."""
DEFLATE_MAX_RATIO = 1032
"""zlib's largest possible compression ratio: a member claiming more is forged."""
_LOCAL_HEADER = struct.Struct("<4s22xHH")
"""A zip local file header: signature, then the name and extra-field lengths (APPNOTE 4.3.7)."""


class FrameStack:
    """An (N, ...) array in a ``frames.npz`` member, read one frame at a time.

    Indexing in increasing order (``stack[i]``, iteration) streams the member; going back
    reopens it. ``np.asarray(stack)`` loads everything (for small runs and tests).
    """

    def __init__(self, npz_path: Path, info: zipfile.ZipInfo, shape: tuple[int, ...], dtype: np.dtype,
                 data_offset: int) -> None:
        self.path, self.member = npz_path, info.filename
        self.shape, self.dtype = shape, dtype
        self._info, self._data_offset = info, data_offset
        self._frame_bytes = math.prod(shape[1:]) * dtype.itemsize
        self._zip: Optional[zipfile.ZipFile] = None
        self._stream = None
        self._next = 0

    def __len__(self) -> int:
        return self.shape[0]

    @property
    def ndim(self) -> int:
        return len(self.shape)

    def _open(self) -> None:
        self.close()
        self._zip = zipfile.ZipFile(self.path)
        self._stream = self._zip.open(self._info)
        self._read(self._data_offset)
        self._next = 0

    def _read(self, n_bytes: int) -> bytes:
        try:
            data = self._stream.read(n_bytes)
        except (OSError, EOFError, zipfile.BadZipFile, ValueError) as err:
            raise ValueError(f"{self.path}: {self.member}: unreadable ({err})") from None
        if len(data) != n_bytes:
            raise ValueError(f"{self.path}: {self.member}: cut short after frame {self._next}")
        return data

    def _frame(self, i: int) -> np.ndarray:
        if not -len(self) <= i < len(self):
            raise IndexError(f"frame {i} of {len(self)}")
        i %= len(self)
        if self._stream is None or i < self._next:
            self._open()
        while self._next < i:  # skip forward
            self._read(self._frame_bytes)
            self._next += 1
        frame = np.frombuffer(self._read(self._frame_bytes), self.dtype).reshape(self.shape[1:])
        self._next += 1
        if self._next == len(self):
            self.close()
        return frame

    def __getitem__(self, index: int | slice) -> np.ndarray:
        if isinstance(index, slice):
            frames = [self._frame(i) for i in range(*index.indices(len(self)))]
            return np.stack(frames) if frames else np.zeros((0, *self.shape[1:]), self.dtype)
        return self._frame(int(index))

    def __iter__(self) -> Iterator[np.ndarray]:
        return (self._frame(i) for i in range(len(self)))

    def __array__(self, dtype: Optional[np.dtype] = None, copy: Optional[bool] = None) -> np.ndarray:
        out = self[:]
        return out if dtype is None else out.astype(dtype)

    def close(self) -> None:
        """Release the open member, if any (reading again reopens it)."""
        if self._zip is not None:
            self._zip.close()
        self._zip = self._stream = None

    __del__ = close


def _member(npz_path: Path, archive: zipfile.ZipFile, name: str) -> Optional[FrameStack]:
    """The array ``name`` of an open npz, its header checked against the member's real size; None if absent."""
    try:
        info = archive.getinfo(name + ".npy")
    except KeyError:
        return None
    where = f"{npz_path}: {name!r}"
    if info.compress_type == zipfile.ZIP_STORED:
        if info.compress_size != info.file_size:
            raise ValueError(f"{where}: stored member with {info.compress_size} bytes claims {info.file_size}")
    elif info.compress_type == zipfile.ZIP_DEFLATED:
        if info.file_size > DEFLATE_MAX_RATIO * info.compress_size + 1024:
            raise ValueError(f"{where}: {info.compress_size} compressed bytes cannot hold the "
                             f"{info.file_size} claimed")
    else:
        raise ValueError(f"{where}: zip compression method {info.compress_type} (expected stored or deflate)")
    with open(npz_path, "rb") as raw:
        raw.seek(info.header_offset)
        local = raw.read(_LOCAL_HEADER.size)
        if len(local) != _LOCAL_HEADER.size or _LOCAL_HEADER.unpack(local)[0] != b"PK\x03\x04":
            raise ValueError(f"{where}: no zip entry at offset {info.header_offset}")
        name_len, extra_len = _LOCAL_HEADER.unpack(local)[1:]
        data_start = info.header_offset + _LOCAL_HEADER.size + name_len + extra_len
        if data_start + info.compress_size > os.fstat(raw.fileno()).st_size:
            raise ValueError(f"{where}: the member runs past the end of the file (truncated?)")
    with archive.open(info) as stream:
        try:
            version = np.lib.format.read_magic(stream)
            read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                           else np.lib.format.read_array_header_2_0)
            shape, fortran_order, dtype = read_header(stream)
            data_offset = stream.tell()
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
            raise ValueError(f"{where}: not a .npy array ({err})") from None
    if dtype.hasobject or fortran_order or not shape:
        raise ValueError(f"{where}: expected a C-ordered numeric array, got {dtype} shape {shape}"
                         f"{' in Fortran order' if fortran_order else ''}")
    claimed = math.prod(shape) * dtype.itemsize
    if data_offset + claimed != info.file_size:
        raise ValueError(f"{where}: header claims shape {shape} {dtype} ({claimed} bytes) "
                         f"but the member holds {info.file_size - data_offset} bytes")
    return FrameStack(npz_path, info, tuple(shape), dtype, data_offset)


@dataclass(frozen=True)
class Frames:
    """The arrays of a ``frames.npz``, headers checked, data not read."""

    camera: FrameStack
    mask: Optional[FrameStack]


def open_frames(npz_path: str | Path, n_rows: int) -> Frames:
    """Check the arrays of ``npz_path`` against the format above and ``n_rows`` telemetry rows.

    Raises ``ValueError`` naming the file and what is wrong; reads only the headers.
    """
    npz_path = Path(npz_path)
    try:
        with zipfile.ZipFile(npz_path) as archive:
            camera = _member(npz_path, archive, "camera")
            mask = _member(npz_path, archive, "mask")
            frame = _member(npz_path, archive, "frame")
    except (OSError, zipfile.BadZipFile, EOFError) as err:
        raise ValueError(f"{npz_path}: unreadable ({err})") from None
    if camera is None:
        raise ValueError(f"{npz_path}: no 'camera' array")
    if (camera.ndim != 4 or camera.shape[-1] != 3 or camera.dtype != np.uint8
            or not all(1 <= side <= MAX_FRAME_SIDE_PX for side in camera.shape[1:3])):
        raise ValueError(f"{npz_path}: 'camera' must be (N, H, W, 3) uint8 with 1 <= H, W <= "
                         f"{MAX_FRAME_SIDE_PX}, got {camera.shape} {camera.dtype}")
    if len(camera) != n_rows:
        raise ValueError(f"{npz_path}: {len(camera)} frames but {n_rows} telemetry rows")
    if mask is not None and (mask.shape != camera.shape[:3] or mask.dtype != np.bool_):
        raise ValueError(f"{npz_path}: 'mask' must be (N, H, W) = {camera.shape[:3]} bool like the camera, "
                         f"got {mask.shape} {mask.dtype}")
    if frame is not None and (frame.shape != camera.shape[:1] or frame.dtype.kind not in "iu"):
        raise ValueError(f"{npz_path}: 'frame' must be ({n_rows},) integer, got {frame.shape} {frame.dtype}")
    return Frames(camera, mask)


def write_frames(npz_path: str | Path, camera: np.ndarray, frame: np.ndarray,
                 mask: Optional[np.ndarray] = None, *, compressed: bool = False) -> None:
    """Write ``frames.npz`` (stored, or deflate-compressed) through its temporary name and a rename.

    ``camera`` may be a memory map: it is written in chunks. The temporary file
    (``controller.runfolder.part_path``: ``frames.part.npz``) is created new
    (``O_EXCL | O_NOFOLLOW``), so a link planted under that name is refused, never followed.
    """
    npz_path = Path(npz_path)
    part = part_path(npz_path)
    if os.path.lexists(part):
        if not part.is_symlink() and part.is_file():
            part.unlink()  # our own leftover of an interrupted write
        else:
            raise ValueError(f"{part}: not a regular file; refusing to write over it")
    fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    arrays = {"camera": camera, "frame": frame, **({} if mask is None else {"mask": mask})}
    with os.fdopen(fd, "wb") as f:
        (np.savez_compressed if compressed else np.savez)(f, **arrays)
    os.replace(part, npz_path)


@dataclass(frozen=True)
class RecordedRun:
    """A run folder: telemetry in memory, frames read on demand."""

    path: Path
    log: dict[str, np.ndarray]
    """The recorded telemetry in this project's column names."""
    camera: Optional[FrameStack]
    """(N, H, W, 3) uint8 RGB frames, or None when the folder has no frames.npz."""
    mask: Optional[FrameStack]
    """(N, H, W) bool masks the car computed, when recorded."""
    is_2019_log: bool

    @property
    def n_frames(self) -> int:
        return len(self.log["t_s"])

    @property
    def frame_shape(self) -> tuple[int, int]:
        """(H, W) of the camera frames (``FRAME_SHAPE`` when the folder has none)."""
        return FRAME_SHAPE if self.camera is None else self.camera.shape[1:3]

    @property
    def kalman_on(self) -> Optional[bool]:
        """Whether the filter drove the car: this project's ``kalman_on`` column; for the 2019 log, its
        stand-ins for a frame without the ball (``nan``/``inf`` with the filter on, ``0.000`` with it
        off). None when the log cannot tell (the 2019 car saw the ball in every frame)."""
        if "kalman_on" in self.log:
            return bool(np.asarray(self.log["kalman_on"], bool).any())
        blind = ~self.log["visible"]
        if "range_m" not in self.log or not blind.any():
            return None
        return not bool(np.all(np.isfinite(np.asarray(self.log["range_m"], float)[blind])))


def project_columns(columns: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], bool]:
    """A telemetry CSV's columns in this project's names (``LOG2019_COLUMNS`` for the 2019 car's log),
    and whether it was the 2019 log."""
    is_2019 = "time_s" in columns and "leader_visible" in columns
    if not is_2019:
        return columns, False
    return {ours: columns[theirs] for theirs, ours in LOG2019_COLUMNS.items() if theirs in columns}, True


def load_run(run_dir: str | Path) -> RecordedRun:
    """Read a run folder's telemetry and check its frames; raises ``ValueError`` with the reason."""
    path = Path(run_dir)
    check_complete(path)
    csv_path = path / CSV_NAME
    if not os.path.lexists(csv_path):
        raise ValueError(f"{path}: no {CSV_NAME} (a run folder holds {NPZ_NAME} and {CSV_NAME})")
    log, is_2019 = project_columns(read_telemetry(csv_path))
    for needed in ("t_s", "visible", "duty_left", "duty_right"):
        if needed not in log:
            raise ValueError(f"{csv_path}: missing column {needed!r}")
    for name in ("duty_left", "duty_right"):
        duty = np.asarray(log[name], float)
        bad = ~((duty >= 0) & (duty <= 1))
        if bad.any():
            raise ValueError(f"{csv_path}:{int(np.argmax(bad)) + 2}: {name} is {float(duty[bad][0]):g}, "
                             "expected a PWM duty in [0, 1] (Eq. 5)")
    log["visible"] = log["visible"].astype(bool)
    if not os.path.lexists(path / NPZ_NAME):
        return RecordedRun(path, log, None, None, is_2019)
    frames = open_frames(path / NPZ_NAME, len(log["t_s"]))
    return RecordedRun(path, log, frames.camera, frames.mask, is_2019)
