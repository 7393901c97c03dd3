"""Where the truck was on the floor: its path rebuilt from a run's own log.

The follower's camera pose at each frame (from the twin driven through the logged duties)
plus the logged range and angle (Eq. 13-14) put the ball on the floor wherever it was seen.
A Rauch-Tung-Striebel smoother (filterpy) on a constant-velocity model smooths those
sightings; each blind span is filled with one arc of constant speed and curvature, the toy
truck's binary drive and steering (Section III), fitted to the smoothed poses at both ends
of the gap; where the camera did not see a ball it could have seen, the arc may hold a stop
(binary throttle: the start's speed, stopped, the end's speed) and keeps the ball's whole disc out
of the view. A sighting cut by the image's edge is not taken as the centre (``edge_cut``): the centre
is solved from the cut disc's geometry (``cut_centre_deg``), or left to the gap's fill as a bound. The
result is a ``twin.sim.leader_path_file.LeaderPath`` (``leader_path.csv``).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.optimize import brentq

from calibration.runs.ball_disc import BALL_DIAMETER_M
from twin.run_summary import blind_runs
from twin.sim.leader_path_file import LeaderPath, wrap_deg

SPEED_NOISE_MPS2 = 0.5
"""Process noise of the smoother: the truck's acceleration, m/s^2 per sqrt(s) (it starts and turns in ~0.3 s)."""
RANGE_SIGMA_FRAC = 0.1
"""One sigma of a logged range, as a fraction of it (Eq. 15 with the flown car's 0.10 r)."""
ANGLE_SIGMA_DEG = 1.0
"""One sigma of a logged angle (Eq. 13's 0.5 deg in R plus the mask centroid's jitter)."""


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


def _arc_from(start_xy: np.ndarray, start_heading_rad: float, end_xy: np.ndarray) -> tuple[float, float]:
    """(length m, curvature 1/m) of the one arc that leaves ``start_xy`` at ``start_heading_rad``
    and reaches ``end_xy``."""
    chord = np.asarray(end_xy, float) - np.asarray(start_xy, float)
    chord_len = float(np.hypot(*chord))
    half = _wrap_rad(math.atan2(chord[1], chord[0]) - start_heading_rad)
    if chord_len == 0.0 or abs(half) < 1e-9:
        return chord_len, 0.0
    length = chord_len * half / math.sin(half)
    return length, 2.0 * half / length


def _azimuth_deg(camera_x_m: np.ndarray, camera_y_m: np.ndarray, camera_yaw_deg: np.ndarray,
                 x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Azimuth of floor points from the camera, clockwise of its heading (Eq. 2)."""
    return wrap_deg(camera_yaw_deg - np.degrees(np.arctan2(y_m - camera_y_m, x_m - camera_x_m)))


PATH_DECIMALS = 6
"""The rebuilt path is rounded to a micrometre and a micro-degree, far above the last bits that differ from one
machine to another (the smoother's 4x4 products run through OpenBLAS, whose kernels are chosen by CPU: 1e-12 deg of
heading, the smoothed velocity's angle), so that ``make scenarios`` writes the same bytes on any machine."""
STOP_STEPS = 21
"""Stop placements tried in a gap the camera did not see (the share of the arc driven before the stop)."""


def _progress(since_s: np.ndarray, gap_s: float, length_m: float, start_mps: float, end_mps: float,
              stop: Optional[float]) -> Optional[np.ndarray]:
    """Arc length covered at ``since_s`` into a gap of ``gap_s``: at constant speed (``stop`` None), or, the
    toy's binary throttle, at the start's speed for ``stop`` of ``length_m``, stopped, then at the end's speed
    to arrive on time (None when the two speeds cannot cover the arc within the gap)."""
    if stop is None:
        return since_s / gap_s * length_m
    if start_mps <= 0 or end_mps <= 0:
        return None
    first_m = stop * length_m
    drive_s, final_s = first_m / start_mps, (length_m - first_m) / end_mps
    if drive_s + final_s > gap_s:
        return None
    resume_s = gap_s - final_s
    return np.where(since_s < drive_s, since_s * start_mps,
                    np.where(since_s < resume_s, first_m, first_m + (since_s - resume_s) * end_mps))


OUT_OF_VIEW_SEARCH_DEG = 90.0
"""How far from the two-ends arc's start heading a gap's arc may start to keep an unseen ball out of view."""
AREA_BAND_FRAC = 0.2
"""The flown car's range noise (Eq. 15 as it ran, ``data/real_runs/README.md``: the range at 0.8 A% and 1.2 A%,
the same band as ``RANGE_SIGMA_FRAC``) takes a mask's area as known within +-20 %. A sighting whose disc reaches
an image edge and whose area (Eq. 14: ~ range^-2) is below 1 - this of an adjacent sighting's lost the rest to
the edge: its centroid is not the ball's centre."""


def angular_radius_deg(range_m: np.ndarray, ball_diameter_m: float) -> np.ndarray:
    """The half-angle the ball subtends at ``range_m`` from the camera: asin(r / D) (a sphere's outline)."""
    return np.degrees(np.arcsin(np.minimum(1.0, ball_diameter_m / 2.0 / np.asarray(range_m, float))))


def edge_cut(visible: np.ndarray, range_m: np.ndarray, angle_deg: np.ndarray, view_deg: tuple[float, float],
             ball_diameter_m: float) -> np.ndarray:
    """-1 / +1 where a sighting was cut by the image's left / right edge, else 0.

    Cut: the disc about the centroid (Eq. 13) reaches past the edge (its radius from its own range,
    Eq. 14, which a cut only shrinks) and its area is below ``1 - AREA_BAND_FRAC`` of an adjacent
    sighting's (the larger, Eq. 14: area ~ range^-2).
    """
    seen = np.asarray(visible, bool)
    range_m, angle_deg = np.asarray(range_m, float), np.asarray(angle_deg, float)
    cut = np.zeros(len(seen), int)
    for i in np.flatnonzero(seen):
        rho = float(angular_radius_deg(range_m[i], ball_diameter_m))
        side = -1 if angle_deg[i] - rho < view_deg[0] else 1 if angle_deg[i] + rho > view_deg[1] else 0
        nearest = min((range_m[j] for j in (i - 1, i + 1) if 0 <= j < len(seen) and seen[j]), default=math.inf)
        if side and (nearest / range_m[i]) ** 2 < 1.0 - AREA_BAND_FRAC:
            cut[i] = side
    return cut


def cut_centre_deg(share: float, edge_deg: float, side: int, rho_deg: float) -> float:
    """The centre of a disc of angular radius ``rho_deg`` that the edge at ``edge_deg`` (``side`` -1 left, +1
    right) leaves ``share`` of in view: its distance inside the edge, c radii, solves the circular segment's
    (acos(-c) + c sqrt(1 - c^2)) / pi = share."""
    share = min(max(share, 0.0), 1.0)
    inside = brentq(lambda c: (math.acos(-c) + c * math.sqrt(1.0 - c * c)) / math.pi - share, -1.0, 1.0)
    return edge_deg - side * inside * rho_deg


def _resolve_cut(cut: np.ndarray, seen: np.ndarray, range_m: np.ndarray, angle_deg: np.ndarray,
                 view_deg: tuple[float, float], ball_diameter_m: float) -> None:
    """Cut sightings next to a whole one become centres, in place: the whole one's range (Eq. 14) and the
    centre of its disc cut to the area seen (``cut_centre_deg``, share = its area over the whole one's), kept
    within the bound (no further in than the seen part's centroid, nor than a whole disc touching the edge).
    Those without a whole neighbour stay cut (``cut`` nonzero): a bound for the gap's fill."""
    was_cut = cut.copy()
    for i in np.flatnonzero(was_cut):
        whole = [j for j in (i - 1, i + 1) if 0 <= j < len(seen) and seen[j] and was_cut[j] == 0]
        if not whole:
            continue
        whole_m = min(range_m[j] for j in whole)
        rho = float(angular_radius_deg(whole_m, ball_diameter_m))
        side, edge = int(cut[i]), view_deg[0] if cut[i] < 0 else view_deg[1]
        centre = cut_centre_deg((whole_m / range_m[i]) ** 2, edge, side, rho)
        if side < 0:
            angle_deg[i] = min(centre, angle_deg[i], edge + rho)
        else:
            angle_deg[i] = max(centre, angle_deg[i], edge - rho)
        range_m[i], cut[i] = whole_m, 0


def _disc_misfits(az_deg: np.ndarray, rho_deg: np.ndarray, cut: np.ndarray, centroid_deg: np.ndarray,
                  view_deg: tuple[float, float]) -> tuple[int, int]:
    """Gap frames where the rebuilt ball disagrees with the camera: (plainly, partly).

    Plainly: an unseen one (``cut`` 0) with its centre in view (half its disc or more), or a cut one whose
    disc does not straddle its edge or whose centre is inside the centroid of the part that was seen (a cut
    disc's centroid lies inside its centre). Partly: an unseen one with only a part of its disc in view.
    """
    left, right = view_deg
    unseen = cut == 0
    centre_in = unseen & (az_deg >= left) & (az_deg <= right)
    disc_in = unseen & (az_deg + rho_deg >= left) & (az_deg - rho_deg <= right)
    cut_left = (cut == -1) & ~((az_deg >= left - rho_deg) & (az_deg <= np.minimum(centroid_deg, left + rho_deg)))
    cut_right = (cut == 1) & ~((az_deg <= right + rho_deg) & (az_deg >= np.maximum(centroid_deg, right - rho_deg)))
    return int(np.sum(centre_in | cut_left | cut_right)), int(np.sum(disc_in & ~centre_in))


def reconstruct(t_s: np.ndarray, camera_x_m: np.ndarray, camera_y_m: np.ndarray, camera_yaw_deg: np.ndarray,
                visible: np.ndarray, range_m: np.ndarray, angle_deg: np.ndarray, ball_ahead_m: float,
                view_deg: Optional[tuple[float, float]] = None,
                hidden: Optional[np.ndarray] = None,
                ball_diameter_m: float = BALL_DIAMETER_M["yellow"]) -> LeaderPath:
    """The truck's path from the follower's camera poses and the logged sightings.

    ``ball_ahead_m``: how far the ball sits ahead of the truck's origin along its heading (the
    model's offset), so that the path is where the truck itself was. With ``view_deg`` (the image's
    azimuth limits, Eq. 13), a sighting cut by an edge (``edge_cut``) is placed by ``_resolve_cut`` or,
    without a whole neighbour, joins the gaps, and a gap whose
    frames are not ``hidden`` (by the sheet) was the ball out of the view: when the arc through both
    ends' poses disagrees with the camera (``_disc_misfits``: an unseen ball's disc of
    ``ball_diameter_m`` in view, a cut one's not straddling its edge), the arc that starts within
    ``OUT_OF_VIEW_SEARCH_DEG`` of that one and leaves the fewest such frames is taken (the plain misfits
    first, then the partial ones; the nearest such start heading), driven at constant speed or with a
    stop (``_progress``: the one nearest constant speed among equals), so the path agrees with what the
    camera did and did not see.
    """
    t_s = np.asarray(t_s, float)
    cam_x, cam_y, cam_yaw = (np.asarray(a, float) for a in (camera_x_m, camera_y_m, camera_yaw_deg))
    seen = np.asarray(visible, bool) & np.isfinite(range_m) & np.isfinite(angle_deg) & (np.asarray(range_m) > 0)
    if seen.sum() < 2:
        raise ValueError(f"the ball is seen in {int(seen.sum())} frame(s); a leader path needs at least 2")
    if isinstance(ball_diameter_m, bool) or not (isinstance(ball_diameter_m, (int, float))
                                                 and 0 < ball_diameter_m < math.inf):
        raise ValueError(f"ball diameter: must be a positive number of metres, got {ball_diameter_m!r}")
    hidden = np.zeros(len(t_s), bool) if hidden is None else np.asarray(hidden, bool)
    range_m, angle_deg = np.where(seen, range_m, 1.0), np.where(seen, angle_deg, 0.0)
    cut = np.zeros(len(t_s), int)
    if view_deg is not None:
        cut = np.where(hidden, 0, edge_cut(seen, range_m, angle_deg, view_deg, ball_diameter_m))
        _resolve_cut(cut, seen, range_m, angle_deg, view_deg, ball_diameter_m)
        if np.sum(seen & (cut == 0)) < 2:
            cut[:] = 0  # too few whole sightings left: the cut ones are all there is
    seen = seen & (cut == 0)
    bx, by = sightings(cam_x, cam_y, cam_yaw, range_m, angle_deg)
    bearings = np.radians(cam_yaw - angle_deg)
    noise = [_sighting_noise(r, b) for r, b in zip(range_m, bearings)]
    states, _ = smooth(t_s, bx, by, seen, noise)
    x, y = states[:, 0].copy(), states[:, 1].copy()
    heading = np.arctan2(states[:, 3], states[:, 2])
    speed = np.hypot(states[:, 2], states[:, 3])
    for first, last in blind_runs(seen):
        before, after = first - 1, last + 1
        if before < 0 or after >= len(t_s):
            continue  # an open end: the smoother's constant-velocity run is the only model there
        start_xy, end_xy = states[before, :2], states[after, :2]
        since_s, gap_s = t_s[first:after] - t_s[before], t_s[after] - t_s[before]
        _, _, start_heading = arc(start_xy, heading[before], end_xy, heading[after])
        stops = [None]  # constant speed over the gap
        if view_deg is not None and not hidden[first:after].any():
            gap = slice(first, after)
            stops += list(np.linspace(1.0, 0.0, STOP_STEPS))

            def fit(h: float, stop: Optional[float]) -> tuple[tuple[int, int], float]:
                """Gap frames at odds with the camera (``_disc_misfits``), and how far the stop moves the truck
                from the constant-speed arc."""
                length, curvature = _arc_from(start_xy, h, end_xy)
                s_m = _progress(since_s, gap_s, length, speed[before], speed[after], stop)
                if s_m is None:
                    return (len(since_s) + 1, 0), math.inf  # the truck cannot cover the arc with that stop
                gx, gy, _ = _along_arc(start_xy, h, curvature, s_m)
                az = _azimuth_deg(cam_x[gap], cam_y[gap], cam_yaw[gap], gx, gy)
                rho = angular_radius_deg(np.hypot(gx - cam_x[gap], gy - cam_y[gap]), ball_diameter_m)
                departure = float(np.max(np.abs(s_m - since_s / gap_s * length)))
                return _disc_misfits(az, rho, cut[gap], angle_deg[gap], view_deg), departure

            offsets = np.radians(np.linspace(-OUT_OF_VIEW_SEARCH_DEG, OUT_OF_VIEW_SEARCH_DEG, 181))

            def key(c: tuple[float, int]) -> tuple[tuple[int, int], float, float]:
                misfits, departure = fit(start_heading + c[0], stops[c[1]])
                return misfits, abs(c[0]), departure

            best = min(((d, i) for d in offsets for i in range(len(stops))), key=key)
            start_heading += best[0]
            stops = [stops[best[1]]]
        length, curvature = _arc_from(start_xy, start_heading, end_xy)
        s_m = _progress(since_s, gap_s, length, speed[before], speed[after], stops[0])
        gx, gy, gh = _along_arc(start_xy, start_heading, curvature, s_m)
        x[first:after], y[first:after], heading[first:after] = gx, gy, gh
    x -= ball_ahead_m * np.cos(heading)
    y -= ball_ahead_m * np.sin(heading)
    return LeaderPath(t_s, *(np.round(a, PATH_DECIMALS) for a in (x, y, wrap_deg(np.degrees(heading)))), seen)
