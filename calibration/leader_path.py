"""Where the truck was on the floor: its path rebuilt from a run's own log.

The follower's camera pose at each frame (from the twin driven through the logged duties)
plus the logged range and angle (Eq. 13-14) put the ball on the floor wherever it was seen.
A Rauch-Tung-Striebel smoother (filterpy) on a constant-velocity model smooths those
sightings; each blind span is filled with one arc of constant speed and curvature, the toy
truck's binary drive and steering (Section III), fitted to the smoothed poses at both ends
of the gap. ``leader_path.csv`` holds the result: ``t_s, x_m, y_m, yaw_deg, source``.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from filterpy.kalman import KalmanFilter

PATH_COLUMNS = ("t_s", "x_m", "y_m", "yaw_deg", "source")
"""The columns of ``leader_path.csv``; ``source`` is ``seen`` or ``filled``."""
SOURCES = ("seen", "filled")

SPEED_NOISE_MPS2 = 0.5
"""Process noise of the smoother: the truck's acceleration, m/s^2 per sqrt(s) (it starts and turns in ~0.3 s)."""
RANGE_SIGMA_FRAC = 0.1
"""One sigma of a logged range, as a fraction of it (Eq. 15 with the flown car's 0.10 r)."""
ANGLE_SIGMA_DEG = 1.0
"""One sigma of a logged angle (Eq. 13's 0.5 deg in R plus the mask centroid's jitter)."""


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
        """(x_m, y_m, yaw_deg) at ``t_s``, linear between rows (the heading along the shorter way round)."""
        x = float(np.interp(t_s, self.t_s, self.x_m))
        y = float(np.interp(t_s, self.t_s, self.y_m))
        yaw = np.degrees(np.unwrap(np.radians(self.yaw_deg)))
        return x, y, float(_wrap_deg(np.interp(t_s, self.t_s, yaw)))

    def write_csv(self, path: str | Path) -> None:
        """``leader_path.csv``: floats as ``repr`` (exact round trip)."""
        with open(path, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(PATH_COLUMNS)
            for row in zip(self.t_s, self.x_m, self.y_m, self.yaw_deg, self.seen):
                writer.writerow([repr(float(v)) for v in row[:4]] + [SOURCES[0] if row[4] else SOURCES[1]])


def read_leader_path(path: str | Path) -> LeaderPath:
    """A ``leader_path.csv``; a bad file raises ``ValueError`` naming it, the line and the column."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: cannot read a leader path ({getattr(err, 'strerror', None) or err})") from None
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
        return LeaderPath(*(np.array(v) for v in values), np.array(seen, bool))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def _wrap_deg(angle_deg: float | np.ndarray) -> np.ndarray:
    """Into [-180, 180)."""
    return (np.asarray(angle_deg, float) + 180.0) % 360.0 - 180.0


def sightings(camera_x_m: np.ndarray, camera_y_m: np.ndarray, camera_yaw_deg: np.ndarray,
              range_m: np.ndarray, angle_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ball on the floor plan: ``range_m`` from the camera at ``angle_deg`` clockwise of its heading (Eq. 2)."""
    bearing = np.radians(camera_yaw_deg - angle_deg)
    return camera_x_m + range_m * np.cos(bearing), camera_y_m + range_m * np.sin(bearing)


def _sighting_noise(range_m: float, bearing_rad: float) -> np.ndarray:
    """2x2 covariance of one sighting: RANGE_SIGMA_FRAC along the line of sight, the angle's across it."""
    along, across = (RANGE_SIGMA_FRAC * range_m) ** 2, (range_m * math.radians(ANGLE_SIGMA_DEG)) ** 2
    c, s = math.cos(bearing_rad), math.sin(bearing_rad)
    rot = np.array([[c, -s], [s, c]])
    return rot @ np.diag([along, across]) @ rot.T


def smooth(t_s: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, seen: np.ndarray,
           noise: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """RTS-smoothed (N, 4) states (x, y, vx, vy) and their covariances on a constant-velocity model.

    ``noise[i]`` is frame i's 2x2 measurement covariance; frames not ``seen`` only predict.
    """
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    first = int(np.argmax(seen))
    kf.x = np.array([x_m[first], y_m[first], 0.0, 0.0])
    kf.P = np.diag([noise[first][0, 0], noise[first][1, 1], 1.0, 1.0])
    dts = np.diff(t_s, prepend=t_s[0])
    fs, qs = [], []
    for dt in dts:
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        g = np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]]) * SPEED_NOISE_MPS2 ** 2
        q = np.zeros((4, 4))
        q[np.ix_([0, 2], [0, 2])] = g
        q[np.ix_([1, 3], [1, 3])] = g
        fs.append(f)
        qs.append(q)
    zs = [np.array([x, y]) if s else None for x, y, s in zip(x_m, y_m, seen)]
    means, covs, _, _ = kf.batch_filter(zs, Fs=fs, Qs=qs, Rs=noise)
    states, covariances, _, _ = kf.rts_smoother(means, covs, Fs=fs, Qs=qs)
    return states, covariances


def arc(start_xy: np.ndarray, start_heading_rad: float, end_xy: np.ndarray,
        end_heading_rad: float) -> tuple[float, float, float]:
    """One arc of constant curvature from ``start_xy`` to ``end_xy``: (length m, curvature 1/m, start heading rad).

    On an arc the chord runs at the mean of the end headings and the heading turns by
    ``delta``; with both ends' headings known, delta is their difference about the chord
    (least squares of the two), and the length is chord / sinc(delta / 2).
    """
    chord = np.asarray(end_xy, float) - np.asarray(start_xy, float)
    chord_len = float(np.hypot(*chord))
    if chord_len == 0.0:
        return 0.0, 0.0, start_heading_rad
    chord_dir = math.atan2(chord[1], chord[0])
    off_start = _wrap_rad(chord_dir - start_heading_rad)
    off_end = _wrap_rad(end_heading_rad - chord_dir)
    delta = off_start + off_end  # each end's heading offset from the chord is delta / 2 on an arc
    half = delta / 2.0
    length = chord_len if abs(half) < 1e-9 else chord_len * half / math.sin(half)
    return length, delta / length, chord_dir - half


def _wrap_rad(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _along_arc(start_xy: np.ndarray, heading_rad: float, curvature: float,
               s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and headings at arc lengths ``s_m`` along an arc."""
    headings = heading_rad + curvature * s_m
    if abs(curvature) < 1e-9:
        return start_xy[0] + s_m * math.cos(heading_rad), start_xy[1] + s_m * math.sin(heading_rad), headings
    x = start_xy[0] + (np.sin(headings) - math.sin(heading_rad)) / curvature
    y = start_xy[1] - (np.cos(headings) - math.cos(heading_rad)) / curvature
    return x, y, headings


def _gaps(seen: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) frame index of each run of frames not seen."""
    gaps, start = [], None
    for i, s in enumerate(seen):
        if not s and start is None:
            start = i
        elif s and start is not None:
            gaps.append((start, i - 1))
            start = None
    if start is not None:
        gaps.append((start, len(seen) - 1))
    return gaps


def reconstruct(t_s: np.ndarray, camera_x_m: np.ndarray, camera_y_m: np.ndarray, camera_yaw_deg: np.ndarray,
                visible: np.ndarray, range_m: np.ndarray, angle_deg: np.ndarray,
                ball_ahead_m: float) -> LeaderPath:
    """The truck's path from the follower's camera poses and the logged sightings.

    ``ball_ahead_m``: how far the ball sits ahead of the truck's origin along its heading (the
    model's offset), so that the path is where the truck itself was.
    """
    t_s = np.asarray(t_s, float)
    seen = np.asarray(visible, bool) & np.isfinite(range_m) & np.isfinite(angle_deg) & (np.asarray(range_m) > 0)
    if seen.sum() < 2:
        raise ValueError(f"the ball is seen in {int(seen.sum())} frame(s); a leader path needs at least 2")
    range_m, angle_deg = np.where(seen, range_m, 1.0), np.where(seen, angle_deg, 0.0)
    bx, by = sightings(np.asarray(camera_x_m), np.asarray(camera_y_m), np.asarray(camera_yaw_deg), range_m, angle_deg)
    bearings = np.radians(np.asarray(camera_yaw_deg) - angle_deg)
    noise = [_sighting_noise(r, b) for r, b in zip(range_m, bearings)]
    states, _ = smooth(t_s, bx, by, seen, noise)
    x, y = states[:, 0].copy(), states[:, 1].copy()
    heading = np.arctan2(states[:, 3], states[:, 2])
    for first, last in _gaps(seen):
        before, after = first - 1, last + 1
        if before < 0 or after >= len(t_s):
            continue  # an open end: the smoother's constant-velocity run is the only model there
        length, curvature, start_heading = arc(states[before, :2], heading[before], states[after, :2], heading[after])
        frac = (t_s[first:after] - t_s[before]) / (t_s[after] - t_s[before])
        gx, gy, gh = _along_arc(states[before, :2], start_heading, curvature, frac * length)
        x[first:after], y[first:after], heading[first:after] = gx, gy, gh
    x -= ball_ahead_m * np.cos(heading)
    y -= ball_ahead_m * np.sin(heading)
    return LeaderPath(t_s, x, y, _wrap_deg(np.degrees(heading)), seen)
