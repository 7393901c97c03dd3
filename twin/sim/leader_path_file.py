"""The truck's path on the floor as data: ``leader_path.csv`` (``t_s, x_m, y_m, yaw_deg, source``).

A recorded run's path is rebuilt from its log by ``calibration.runs.leader_path_rebuild``; a scenario can move
the truck along such a path instead of driving it from remote-control commands.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.tomlfile import read_text_file
from twin.sim.room import ROOM_TEXT, first_off_floor

PATH_COLUMNS = ("t_s", "x_m", "y_m", "yaw_deg", "source")
"""The columns of ``leader_path.csv``; ``source`` is ``seen`` or ``filled``."""
SOURCES = ("seen", "filled")
KNOT_TOLERANCE_S = 1e-9
"""A time this close to a row's is that row's (sums of 2 ms steps differ from their product in the last bit)."""
MAX_TRUCK_SPEED_MPS = 2.0
"""The truck's top speed on a path or a program: twice the fastest the 2019 truck was seen (0.96 m/s rebuilt
from the logs, 0.9 m/s on the overhead videos)."""
MAX_PATH_BYTES = 16 << 20
"""A leader_path.csv is at most 16 MiB (an hour at 15 frames a second is about 4 MB); a larger one is refused unread."""


@dataclass(frozen=True)
class LeaderPath:
    """The truck's floor position and heading (counter-clockwise from +x) at each frame's time."""

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_deg: np.ndarray
    seen: np.ndarray
    """True where the ball was seen in that frame, False where the path is filled."""

    def __post_init__(self) -> None:
        n = len(self.t_s)
        if n < 2 or any(len(a) != n for a in (self.x_m, self.y_m, self.yaw_deg, self.seen)):
            raise ValueError(f"a leader path needs >= 2 rows of equal length, got {n}")
        if not (np.all(np.isfinite(self.t_s)) and np.all(np.diff(self.t_s) > 0)):
            raise ValueError("leader path: t_s must be finite and increasing")
        if not all(np.all(np.isfinite(a)) for a in (self.x_m, self.y_m, self.yaw_deg)):
            raise ValueError("leader path: x_m, y_m and yaw_deg must be finite")

    def pose_at(self, t_s: float) -> tuple[float, float, float]:
        """(x_m, y_m, yaw_deg) at ``t_s``: a row's own values at its time (within ``KNOT_TOLERANCE_S``),
        linear between rows (the heading along the shorter way round), the first or last row outside them."""
        row = int(np.clip(np.searchsorted(self.t_s, t_s), 1, len(self.t_s) - 1))
        row = row if abs(self.t_s[row] - t_s) <= abs(self.t_s[row - 1] - t_s) else row - 1
        if abs(self.t_s[row] - t_s) <= KNOT_TOLERANCE_S:
            return float(self.x_m[row]), float(self.y_m[row]), float(self.yaw_deg[row])
        x = float(np.interp(t_s, self.t_s, self.x_m))
        y = float(np.interp(t_s, self.t_s, self.y_m))
        yaw = np.degrees(np.unwrap(np.radians(self.yaw_deg)))
        return x, y, float(wrap_deg(np.interp(t_s, self.t_s, yaw)))

    def write_csv(self, path: str | Path) -> None:
        """``leader_path.csv``: floats as ``repr`` (exact round trip)."""
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(PATH_COLUMNS)
            for row in zip(self.t_s, self.x_m, self.y_m, self.yaw_deg, self.seen):
                writer.writerow([repr(float(v)) for v in row[:4]] + [SOURCES[0] if row[4] else SOURCES[1]])


def read_leader_path(path: str | Path) -> LeaderPath:
    """A ``leader_path.csv``, on the room's floor at the truck's speeds at most; a bad file raises ``ValueError``
    naming it, the line and the column."""
    path = Path(path)
    text = read_text_file(path, "leader path", MAX_PATH_BYTES, expected="a leader_path.csv")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as err:
        raise ValueError(f"{path}: not a CSV file ({err})") from None
    if not rows or tuple(c.strip() for c in rows[0]) != PATH_COLUMNS:
        raise ValueError(f"{path}: the header must be {','.join(PATH_COLUMNS)}")
    values: list[list[float]] = [[], [], [], []]
    seen: list[bool] = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(PATH_COLUMNS):
            raise ValueError(f"{path}:{line}: expected {len(PATH_COLUMNS)} fields, got {len(row)}")
        for i, name in enumerate(PATH_COLUMNS[:4]):
            try:
                values[i].append(float(row[i]))
            except ValueError:
                raise ValueError(f"{path}:{line}: column {name!r}: {row[i][:40]!r} is not a number") from None
        if row[4].strip() not in SOURCES:
            raise ValueError(f"{path}:{line}: column 'source': {row[4][:40]!r} is not one of {SOURCES}")
        seen.append(row[4].strip() == SOURCES[0])
    try:
        leader = LeaderPath(*(np.array(v) for v in values), np.array(seen, bool))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    _check_on_floor_at_truck_speed(path, leader)
    return leader


def _check_on_floor_at_truck_speed(path: Path, leader: LeaderPath) -> None:
    """``ValueError`` naming the line of the first row before the path's start, off the floor or too fast to reach."""
    if leader.t_s[0] < 0:
        raise ValueError(f"{path}:2: t_s is {leader.t_s[0]:g}, expected a time >= 0 s")
    off = first_off_floor(leader.x_m, leader.y_m)
    if off is not None:
        raise ValueError(f"{path}:{off + 2}: x_m, y_m ({leader.x_m[off]:g}, {leader.y_m[off]:g}) "
                         f"is outside {ROOM_TEXT}")
    speed_mps = np.hypot(np.diff(leader.x_m), np.diff(leader.y_m)) / np.diff(leader.t_s)
    fast = int(np.argmax(speed_mps))
    if speed_mps[fast] > MAX_TRUCK_SPEED_MPS:
        raise ValueError(f"{path}:{fast + 3}: the truck would move at {speed_mps[fast]:.3g} m/s from the row above, "
                         f"above its {MAX_TRUCK_SPEED_MPS:g} m/s")


def wrap_deg(angle_deg: float | np.ndarray) -> np.ndarray:
    """Into [-180, 180)."""
    return (np.asarray(angle_deg, float) + 180.0) % 360.0 - 180.0
