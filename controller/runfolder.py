"""Writing a run folder safely: one writer at a time, whole files only, a mark while incomplete.

    with RunFolder(out_dir, clears=RUN_OUTPUTS) as folder:
        write(folder.part(out_dir / "telemetry.csv"))   # telemetry.part.csv
        ...
        folder.commit()                                 # renamed into place, the mark removed

- **Lock.** ``RunFolder`` holds an exclusive ``flock`` on ``LOCK_NAME`` in the folder; a second
  writer is refused at once with a ``ValueError`` (nothing of the first run is touched).
- **Stale outputs.** The files named in ``clears`` (this project's outputs, and their temporary
  names) are removed when the folder is opened, so a rerun never leaves an old ``summary.json`` or
  ``frames.npz`` beside new telemetry. Other files in the folder are never touched.
- **Whole files.** Every output is written under its temporary name (``part``) and renamed into
  place by ``commit``: a reader sees a complete file or none.
- **Incomplete runs.** With ``mark``, the folder holds ``INCOMPLETE_MARKER`` from the start to
  ``commit``. A run killed outright (``kill -9``, a power cut) leaves it; ``check_complete``, which
  the readers call, refuses such a folder. A run stopped by an exception (Ctrl-C, an error) removes
  its temporary files and the mark on the way out.
"""
from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path
from typing import Iterable, Optional

LOCK_NAME = ".run.lock"
"""The lock file (left in the folder: removing it would let a waiting writer lock a stale inode)."""
INCOMPLETE_MARKER = "INCOMPLETE"
"""Present while a run is being written, and after one that was killed."""
PART_TAG = ".part"


def part_path(path: Path) -> Path:
    """The temporary name of an output, keeping its suffix (tools pick the format from it):
    ``run.mp4`` -> ``run.part.mp4``."""
    return path.with_name(f"{path.stem}{PART_TAG}{path.suffix}")


def check_complete(folder: Path) -> None:
    """Raise ``ValueError`` when ``folder`` is missing, not a folder, or holds an incomplete run."""
    folder = Path(folder)
    if not folder.exists():
        raise ValueError(f"{folder}: no such run folder")
    if not folder.is_dir():
        raise ValueError(f"{folder}: not a folder, expected a run folder")
    if (folder / INCOMPLETE_MARKER).exists():
        raise ValueError(f"{folder}: an incomplete run ({INCOMPLETE_MARKER} is present: the run was killed or "
                         "is still being written); run it again")


def _remove(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink()


class RunFolder:
    """An output folder being written by one writer; see the module's docstring."""

    def __init__(self, path: str | Path, *, clears: Iterable[str] = (), mark: bool = True) -> None:
        self.path = Path(path)
        self.clears = tuple(clears)
        self.mark = mark
        self._parts: dict[Path, Path] = {}
        self._lock_fd: Optional[int] = None

    def open(self) -> "RunFolder":
        """Create and lock the folder, clear the stale outputs, mark it incomplete."""
        if self.path.exists() and not self.path.is_dir():
            raise ValueError(f"{self.path}: is a file, expected a folder for the run's outputs")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise ValueError(f"{self.path}: cannot make this folder: a part of the path is a file") from None
        fd = os.open(self.path / LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ValueError(f"{self.path}: another run is writing into this folder; "
                             "wait for it or choose another folder") from None
        self._lock_fd = fd
        for name in self.clears:
            _remove(self.path / name)
            _remove(part_path(self.path / name))
        if self.mark:
            (self.path / INCOMPLETE_MARKER).write_text(
                f"started {time.strftime('%Y-%m-%dT%H:%M:%S%z')} by process {os.getpid()}; "
                "this file stays if the run did not finish\n", encoding="utf-8")
        return self

    def part(self, path: str | Path) -> Path:
        """The temporary name to write ``path`` under until ``commit``."""
        path = Path(path)
        self._parts[path] = part_path(path)
        return self._parts[path]

    def commit(self) -> None:
        """Rename every written output into place, then remove the mark."""
        for final, part in self._parts.items():
            if part.exists():
                os.replace(part, final)
        self._parts.clear()
        if self.mark:
            _remove(self.path / INCOMPLETE_MARKER)

    def abort(self) -> None:
        """Remove the temporary files and the mark (the run stopped on an exception)."""
        for part in self._parts.values():
            _remove(part)
        self._parts.clear()
        if self.mark:
            _remove(self.path / INCOMPLETE_MARKER)

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "RunFolder":
        return self.open()

    def __exit__(self, exc_type: object, *exc: object) -> None:
        try:
            if exc_type is not None:
                self.abort()
        finally:
            self.close()
