"""Opening a file that must be a regular one: the one safe open of params files and run folders."""
from __future__ import annotations

import os
import stat
from pathlib import Path


def open_regular(path: Path, flags: int = os.O_RDONLY, *, what: str, expected: str,
                 follow_symlinks: bool = True) -> int:
    """A descriptor of the regular file ``path``, opened with ``flags``.

    It is opened without blocking, so a FIFO or a device is refused before a byte is read, and,
    unless ``follow_symlinks``, without following a symlink (a link planted in a run folder).
    Any problem is a ``ValueError`` starting with the path: ``no such WHAT file``, ``a symlink,
    expected EXPECTED; refusing to follow it``, ``is a directory, expected EXPECTED``, ``not a
    regular file, expected EXPECTED``, ``cannot open: REASON``.
    """
    try:
        fd = os.open(path, flags | os.O_NONBLOCK | (0 if follow_symlinks else os.O_NOFOLLOW))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such {what} file") from None
    except OSError as err:
        if not follow_symlinks and os.path.islink(path):
            raise ValueError(f"{path}: a symlink, expected {expected}; refusing to follow it") from None
        if os.path.isdir(path):  # opening a folder for writing fails before its kind is known
            raise ValueError(f"{path}: is a directory, expected {expected}") from None
        raise ValueError(f"{path}: cannot open: {err.strerror or err}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = "is a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise ValueError(f"{path}: {kind}, expected {expected}")
    return fd
