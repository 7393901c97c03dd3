"""Floor tracks in metres from the 2019 overhead videos: camera model, tracks, circle fit, event alignment.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "calibration/overhead/tracks.py".
"""
from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from calibration.overhead import detection as detect
from calibration.overhead import vanishing
from calibration.runs import ball_disc
from calibration.runs.ball_disc import sphere_range_m
from controller.tomlfile import brief

BALL_DIAMETER_M = ball_disc.BALL_DIAMETER_M["yellow"]
"""The 2019 runs' yellow ball."""
BALL_CENTER_HEIGHT_M = 0.165
"""models/leader/truck.xml, site ``ball_center``: the ball's plane of a clip without hub labels."""
HUB_HEIGHT_M = 0.032
"""The toy truck's wheel hubs above the floor: the axles of its 6.4 cm tyres (models/leader/truck.xml)."""
FOLLOWER_POINT_HEIGHT_M = 0.04
"""The follower's blob centre: about the chassis plate (65 mm wheels, axle at 32.5 mm)."""
IMAGE_SIZE_PX = (1280, 720)
MAX_VIDEO_S = 3600.0
"""The longest overhead clip a calibration file's times may point into (the 2019 clips last 10-40 s)."""


@dataclasses.dataclass(frozen=True)
class FloorCamera:
    """A pinhole camera above a flat floor (see the module docstring for the frame)."""

    focal_px: float
    height_m: float
    pitch_deg: float
    cx_px: float = IMAGE_SIZE_PX[0] / 2
    cy_px: float = IMAGE_SIZE_PX[1] / 2

    def _rotation(self) -> np.ndarray:
        """Rows: the camera's x (right), y (down), z (forward) axes in the floor frame."""
        p = math.radians(self.pitch_deg)
        return np.array([[1.0, 0.0, 0.0],
                         [0.0, -math.sin(p), -math.cos(p)],
                         [0.0, math.cos(p), -math.sin(p)]])

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 2) pixels (u, v) of (N, 3) floor-frame points (x, y, z) in m."""
        points = np.atleast_2d(np.asarray(points_m, float))
        cam = (points - np.array([0.0, 0.0, self.height_m])) @ self._rotation().T
        return np.column_stack([self.cx_px + self.focal_px * cam[:, 0] / cam[:, 2],
                                self.cy_px + self.focal_px * cam[:, 1] / cam[:, 2]])

    def to_floor(self, pixels: np.ndarray, z_m: float | np.ndarray = 0.0) -> np.ndarray:
        """(N, 2) floor points (x, y) in m where the rays of (N, 2) pixels meet the plane at height ``z_m``.

        Pixels at or above that plane's horizon give NaN.
        """
        pix = np.atleast_2d(np.asarray(pixels, float))
        rays = np.column_stack([(pix[:, 0] - self.cx_px) / self.focal_px,
                                (pix[:, 1] - self.cy_px) / self.focal_px, np.ones(len(pix))]) @ self._rotation()
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (np.asarray(z_m, float) - self.height_m) / rays[:, 2]
        t = np.where(t > 0, t, np.nan)
        return np.column_stack([t * rays[:, 0], t * rays[:, 1]])

    def horizon_v_px(self) -> float:
        """The image row of the horizon (where the floor's parallel lines meet)."""
        return self.cy_px - self.focal_px * math.tan(math.radians(self.pitch_deg))

    def range_m(self, floor_xy_m: np.ndarray, z_m: float) -> np.ndarray:
        """Distance from the camera to the points (x, y) at height ``z_m``."""
        xy = np.atleast_2d(floor_xy_m)
        return np.sqrt(xy[:, 0] ** 2 + xy[:, 1] ** 2 + (z_m - self.height_m) ** 2)


# ---------------------------------------------------------------- the hand-labelled run file

@dataclasses.dataclass(frozen=True)
class RunCalibration:
    """A run's ``data/overhead/<run>.toml``: labelled pixels and the fitted camera."""

    name: str
    camera: FloorCamera
    floor_polygon_px: np.ndarray
    ball_start_px: tuple[float, float]
    ball_start_diameter_px: float
    follower_start_px: tuple[float, float]
    still_until_s: float
    lengths: tuple["KnownLength", ...] = ()
    ball_height_m: float = BALL_CENTER_HEIGHT_M
    """The plane of the ball's centre: measured over the truck's hubs (``ball_height_over_hubs_m``) when
    ``[labels]`` has ``truck_hubs_px`` and ``ball_over_hubs_px``."""
    seam_pitch: Optional[vanishing.SeamPitch] = None
    """The pitch the ``[[seam]]`` labels give (:func:`calibration.overhead.vanishing.pitch_from_seams`), when given;
    ``camera.pitch_deg`` is checked against it on loading."""
    log_offset_s: Optional[float] = None
    """``[alignment] log_offset_s``: video time minus the onboard log's time, s (None when not measured)."""


_KEYS = {"": {"name", "camera", "labels", "alignment", "length", "seam", "circle"},
         "camera": {"focal_px", "height_m", "pitch_deg"},
         "labels": {"floor_polygon_px", "ball_start_px", "ball_start_diameter_px", "follower_start_px",
                    "truck_hubs_px", "ball_over_hubs_px"},
         "alignment": {"still_until_s", "log_offset_s", "log_offset_sigma_s"},
         "length": {"what", "video_t_s", "a_px", "b_px", "z_m", "length_m"},
         "seam": {"what", "a_px", "b_px"}}
"""The keys of each table of a calibration file (``[circle.*]``, the fitted circles, are free-form)."""


SEAM_PITCH_SIGMAS = 3.0
"""``camera.pitch_deg`` within this many of the seams' standard errors of their pitch, or the file is refused."""


def _check_keys(table: Any, name: str) -> None:
    """``ValueError`` naming the table's first key that is none of ``_KEYS[name]``: a typo is not ignored."""
    if not isinstance(table, dict):
        raise ValueError(f"{name or 'the file'}: expected a table, got {brief(table)}")
    unknown = sorted(set(table) - _KEYS[name])
    if unknown:
        raise ValueError(f"unknown key {name + '.' if name else ''}{unknown[0]}; expected some of "
                         f"{', '.join(sorted(_KEYS[name]))}")


def _pairs(value: Any, what: str, at_least: int = 1) -> np.ndarray:
    """``value`` as (N, 2) pixels of the overhead frame (``IMAGE_SIZE_PX``), N >= ``at_least``."""
    try:
        array = np.asarray(value, float)
    except (TypeError, ValueError, OverflowError):
        array = np.zeros((0, 0))
    if array.ndim != 2 or array.shape[1] != 2 or not np.all(np.isfinite(array)):
        raise ValueError(f"{what}: expected a list of [u, v] pixel pairs")
    if len(array) < at_least:
        raise ValueError(f"{what}: {len(array)} point(s), expected at least {at_least}")
    inside = (array >= 0).all(axis=1) & (array <= IMAGE_SIZE_PX).all(axis=1)
    if not inside.all():
        u, v = array[int(np.argmin(inside))]
        raise ValueError(f"{what}: [{u:g}, {v:g}] is outside the {IMAGE_SIZE_PX[0]} x {IMAGE_SIZE_PX[1]} frame")
    return array


def _positive(value: Any, what: str, high: float) -> float:
    """``value`` as a number in (0, ``high``]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= high:
        raise ValueError(f"{what}: expected a number in (0, {high:g}], got {brief(value)}")
    return float(value)


def calibration_from_dict(data: dict[str, Any]) -> RunCalibration:
    """Validate and build a :class:`RunCalibration` from the TOML tables: every key known, every pixel in the
    frame, the floor polygon of 3 points or more, the ball's diameter in (0, the frame's height]."""
    _check_keys(data, "")
    for name in ("camera", "labels", "alignment"):
        if name in data:
            _check_keys(data[name], name)
    try:
        cam, labels = data["camera"], data["labels"]
        camera = FloorCamera(focal_px=float(cam["focal_px"]), height_m=float(cam["height_m"]),
                             pitch_deg=float(cam["pitch_deg"]))
        ball = _pairs([labels["ball_start_px"]], "labels.ball_start_px")[0]
        follower = _pairs([labels["follower_start_px"]], "labels.follower_start_px")[0]
        diameter_px = _positive(labels["ball_start_diameter_px"], "labels.ball_start_diameter_px", IMAGE_SIZE_PX[1])
        polygon = _pairs(labels["floor_polygon_px"], "labels.floor_polygon_px", at_least=3)
    except KeyError as err:
        raise ValueError(f"missing key {err}") from None
    if not (100 < camera.focal_px < 10000 and 0.02 < camera.height_m < 3 and -60 < camera.pitch_deg < 60):
        raise ValueError(f"camera out of range: {camera}")
    alignment = data.get("alignment", {})
    still_until_s = alignment.get("still_until_s", 1.0)
    if isinstance(still_until_s, bool) or not isinstance(still_until_s, (int, float)) \
            or not 0 <= still_until_s < MAX_VIDEO_S:
        raise ValueError(f"alignment.still_until_s: expected a video time in [0, {MAX_VIDEO_S:g}) s, "
                         f"got {brief(still_until_s)}")
    log_offset_s = alignment.get("log_offset_s")
    if log_offset_s is not None and (isinstance(log_offset_s, bool) or not isinstance(log_offset_s, (int, float))
                                     or not abs(log_offset_s) < MAX_VIDEO_S):
        raise ValueError(f"alignment.log_offset_s: expected a time within +-{MAX_VIDEO_S:g} s, "
                         f"got {brief(log_offset_s)}")
    lengths = data.get("length", [])
    if not isinstance(lengths, list):
        raise ValueError("length: expected an array of tables [[length]]")
    ball_height = BALL_CENTER_HEIGHT_M
    if "truck_hubs_px" in labels or "ball_over_hubs_px" in labels:
        try:
            hubs, ball_over = (_pairs([labels[key]], f"labels.{key}")[0]
                               for key in ("truck_hubs_px", "ball_over_hubs_px"))
        except KeyError as err:
            raise ValueError(f"labels: truck_hubs_px and ball_over_hubs_px go together; missing {err}") from None
        ball_height = ball_height_over_hubs_m(camera, ball_over, hubs)
    return RunCalibration(seam_pitch=_seam_pitch(data.get("seam"), camera),
                          lengths=tuple(known_length_from_dict(entry) for entry in lengths), ball_height_m=ball_height,
                          name=str(data.get("name", "")), camera=camera, floor_polygon_px=polygon,
                          ball_start_px=(float(ball[0]), float(ball[1])), ball_start_diameter_px=diameter_px,
                          follower_start_px=(float(follower[0]), float(follower[1])),
                          still_until_s=float(still_until_s),
                          log_offset_s=None if log_offset_s is None else float(log_offset_s))


def _seam_pitch(seams: Any, camera: FloorCamera) -> Optional[vanishing.SeamPitch]:
    """The ``[[seam]]`` labels' pitch (None without them); ``ValueError`` if ``camera.pitch_deg`` is not it."""
    if seams is None:
        return None
    if not isinstance(seams, list):
        raise ValueError("seam: expected an array of tables [[seam]]")
    for entry in seams:
        _check_keys(entry, "seam")
    try:
        ends = [_pairs([entry["a_px"], entry["b_px"]], f"seam {k + 1}: a_px/b_px") for k, entry in enumerate(seams)]
    except KeyError as err:
        raise ValueError(f"seam: missing key {err}") from None
    found = vanishing.pitch_from_seams(ends, camera.focal_px, camera.cy_px)
    if abs(camera.pitch_deg - found.pitch_deg) > SEAM_PITCH_SIGMAS * found.pitch_sigma_deg:
        raise ValueError(f"camera.pitch_deg {camera.pitch_deg:g}: the [[seam]] labels give {found.pitch_deg:.3f} "
                         f"+- {found.pitch_sigma_deg:.3f} deg at focal_px {camera.focal_px:g}")
    return found


def load_calibration(path: str | Path) -> RunCalibration:
    """Read a run's overhead calibration TOML (one-line ``ValueError`` on any problem)."""
    from controller.tomlfile import load_toml

    return load_toml(path, calibration_from_dict, "overhead calibration")


def ball_height_over_hubs_m(camera: FloorCamera, ball_px: Sequence[float], hubs_px: Sequence[float],
                            hubs_z_m: float = HUB_HEIGHT_M) -> float:
    """How high the ball's centre stands, from one frame of the truck at rest: the height at which the
    ball's ray (seen at ``ball_px``) stands over the floor point under its wheel hubs' centroid (seen at
    ``hubs_px``, ``hubs_z_m`` up), along the line from the camera's foot to that point (the ball sits
    over the truck's middle; its 2 cm behind the body's origin is within the labels' few pixels).

    A ray's floor point moves linearly with the plane's height, so two heights give the one where the
    ball's ray is over the hubs' point."""
    ground = camera.to_floor(np.array([hubs_px], float), hubs_z_m)[0]
    if not np.all(np.isfinite(ground)):
        raise ValueError(f"labels.truck_hubs_px {list(hubs_px)}: above the horizon")
    away = ground / np.linalg.norm(ground)
    low_m, high_m = 0.0, camera.height_m / 2.0
    low, high = ((camera.to_floor(np.array([ball_px], float), z)[0] - ground) @ away for z in (low_m, high_m))
    height_m = low_m + (high_m - low_m) * low / (low - high) if np.isfinite(low - high) and low != high else math.nan
    if not 0.0 < height_m < camera.height_m:
        raise ValueError(f"labels.ball_over_hubs_px {list(ball_px)}: its ray stands over the hubs at no height "
                         f"between the floor and the camera")
    return float(height_m)


# ---------------------------------------------------------------- lengths that are not the ball

@dataclasses.dataclass(frozen=True)
class KnownLength:
    """A length of known size seen across the line of sight, labelled by hand in one video frame.

    ``a_px`` and ``b_px`` are its ends; its middle stands ``z_m`` above the floor. Seen across the line of
    sight, it spans ``focal_px * length_m / depth`` pixels, so the camera's depth there gives it in metres.
    """

    what: str
    video_t_s: float
    a_px: tuple[float, float]
    b_px: tuple[float, float]
    z_m: float
    length_m: float


def known_length_from_dict(entry: Any) -> KnownLength:
    """One ``[[length]]`` table of a run's calibration file."""
    _check_keys(entry, "length")
    try:
        ends = _pairs([entry["a_px"], entry["b_px"]], "length.a_px/b_px")
        label = KnownLength(what=str(entry["what"]), video_t_s=float(entry["video_t_s"]),
                            a_px=(float(ends[0, 0]), float(ends[0, 1])), b_px=(float(ends[1, 0]), float(ends[1, 1])),
                            z_m=float(entry["z_m"]), length_m=float(entry["length_m"]))
    except KeyError as err:
        raise ValueError(f"length: missing key {err}") from None
    if not (0 <= label.z_m < 1 and 0 < label.length_m < 2 and 0 <= label.video_t_s < MAX_VIDEO_S):
        raise ValueError(f"length {label.what!r}: z_m, length_m or video_t_s out of range")
    return label


def _depth_m(camera: FloorCamera, pixels: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """The camera-frame depth of the points where the rays of ``pixels`` meet the planes ``z_m`` up."""
    xy = camera.to_floor(pixels, z_m)
    points = np.column_stack([xy, z_m]) - np.array([0.0, 0.0, camera.height_m])
    return points @ camera._rotation()[2]


def measured_lengths_m(camera: FloorCamera, labels: Sequence[KnownLength]) -> np.ndarray:
    """The labelled lengths in metres as ``camera`` sees them (pixels times depth over focal length)."""
    a, b = (np.array([getattr(label, end) for label in labels], float) for end in ("a_px", "b_px"))
    z = np.array([label.z_m for label in labels], float)
    return np.hypot(*(a - b).T) * _depth_m(camera, (a + b) / 2, z) / camera.focal_px


@dataclasses.dataclass(frozen=True)
class ScaleCheck:
    """Known lengths as a camera sees them: the mean of measured over true, its standard error, the spread."""

    ratio: float
    ratio_sigma: float
    ratios: tuple[float, ...]


def check_scale(camera: FloorCamera, labels: Sequence[KnownLength]) -> ScaleCheck:
    """How long ``camera`` makes the known lengths, over their true lengths (1 for a true floor scale)."""
    if not labels:
        raise ValueError("no known lengths to check the scale with")
    ratios = measured_lengths_m(camera, labels) / np.array([label.length_m for label in labels])
    sigma = float(np.std(ratios, ddof=1) / math.sqrt(len(ratios))) if len(ratios) > 1 else math.nan
    return ScaleCheck(float(np.mean(ratios)), sigma, tuple(float(r) for r in ratios))


def height_for_lengths(camera: FloorCamera, labels: Sequence[KnownLength]) -> float:
    """The camera height (focal length and pitch kept) at which the known lengths' mean ratio to the truth is 1.

    With the rays fixed, every depth to a plane z up scales as (height - z), so each ratio is q (height - z)
    and the mean is linear in the height. A ball that looks uniformly big shrinks every range by one factor,
    which moves the fitted height but not the pitch, so the pitch from the ball sightings stands.
    """
    z = np.array([label.z_m for label in labels], float)
    true = np.array([label.length_m for label in labels], float)
    q = measured_lengths_m(camera, labels) / true / (camera.height_m - z)
    return float((len(q) + np.sum(q * z)) / np.sum(q))


# ---------------------------------------------------------------- calibration fits

def ball_points(camera: FloorCamera, pixels: np.ndarray, diameter_px: np.ndarray) -> np.ndarray:
    """(N, 3) floor-frame centres of balls seen at ``pixels`` with these apparent diameters.

    The range comes from the size alone: a sphere of radius r at range D subtends 2 asin(r / D).
    """
    pix = np.atleast_2d(np.asarray(pixels, float))
    range_m = sphere_range_m(diameter_px, camera.focal_px, BALL_DIAMETER_M)
    rays = np.column_stack([(pix[:, 0] - camera.cx_px) / camera.focal_px,
                            (pix[:, 1] - camera.cy_px) / camera.focal_px, np.ones(len(pix))]) @ camera._rotation()
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    return np.array([0.0, 0.0, camera.height_m]) + range_m[:, None] * rays


@dataclasses.dataclass(frozen=True)
class HeightPitchFit:
    """The camera's height and pitch from ball sightings at a given focal length."""

    camera: FloorCamera
    height_sigma_m: float
    pitch_sigma_deg: float
    rms_m: float
    sightings: int


def fit_height_pitch(pixels: np.ndarray, diameter_px: np.ndarray, focal_px: float) -> HeightPitchFit:
    """Height and pitch that put every ball sighting's centre 16.5 cm above the floor (robust least squares).

    The residual of a sighting is its centre's height (from its size and its ray) minus 0.165 m.
    """
    keep = np.all(np.isfinite(pixels), axis=1) & np.isfinite(diameter_px)
    pix, diam = pixels[keep], diameter_px[keep]
    if len(pix) < 5:
        raise ValueError(f"{len(pix)} ball sightings: at least 5 are needed to fit the camera")

    def residual(p: np.ndarray) -> np.ndarray:
        camera = FloorCamera(focal_px=focal_px, height_m=p[0], pitch_deg=p[1])
        return ball_points(camera, pix, diam)[:, 2] - BALL_CENTER_HEIGHT_M

    fit = least_squares(residual, [0.3, 5.0], loss="soft_l1", f_scale=0.02)
    dof = max(len(pix) - 2, 1)
    inlier = np.abs(fit.fun) < 3 * 1.4826 * np.median(np.abs(fit.fun))
    cov = np.linalg.pinv(fit.jac.T @ fit.jac) * float(np.sum(fit.fun[inlier] ** 2)) / dof
    return HeightPitchFit(FloorCamera(focal_px=focal_px, height_m=float(fit.x[0]), pitch_deg=float(fit.x[1])),
                          math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1]),
                          float(np.sqrt(np.mean(fit.fun[inlier] ** 2))), int(len(pix)))


# ---------------------------------------------------------------- circle

@dataclasses.dataclass(frozen=True)
class CircleFit:
    """A circle driven on the floor: centre, radius, speed and sense, with standard errors."""

    center_x_m: float
    center_y_m: float
    radius_m: float
    radius_sigma_m: float
    speed_mps: float
    speed_sigma_mps: float
    yaw_rate_dps: float
    direction: str
    rms_m: float
    points: int


def fit_circle(t_s: np.ndarray, x_m: np.ndarray, y_m: np.ndarray) -> CircleFit:
    """Geometric least-squares circle through the points, and the angular rate from the unwrapped angle.

    Positive rate is counter-clockwise seen from above (x right, y forward, z up).
    """
    t, x, y = (np.asarray(v, float) for v in (t_s, x_m, y_m))
    keep = np.isfinite(t) & np.isfinite(x) & np.isfinite(y)
    t, x, y = t[keep], x[keep], y[keep]
    if len(t) < 5:
        raise ValueError("fewer than 5 points to fit a circle")
    design = np.column_stack([x, y, np.ones_like(x)])
    (a, b, c), *_ = np.linalg.lstsq(design, x ** 2 + y ** 2, rcond=None)
    start = np.array([a / 2, b / 2, math.sqrt(max(c + a * a / 4 + b * b / 4, 1e-9))])
    fit = least_squares(lambda p: np.hypot(x - p[0], y - p[1]) - p[2], start)
    cx, cy, radius = fit.x
    residual = fit.fun
    dof = max(len(t) - 3, 1)
    cov = np.linalg.pinv(fit.jac.T @ fit.jac) * float(residual @ residual) / dof
    angle = np.unwrap(np.arctan2(y - cy, x - cx))
    (rate, _), rate_cov = np.polyfit(t, angle, 1, cov=True)
    rate_sigma = math.sqrt(rate_cov[0, 0])
    radius_sigma = math.sqrt(cov[2, 2])
    speed = abs(rate) * radius
    speed_sigma = math.hypot(rate_sigma * radius, abs(rate) * radius_sigma)
    return CircleFit(float(cx), float(cy), float(radius), radius_sigma, float(speed), speed_sigma,
                     math.degrees(rate), "counter-clockwise" if rate > 0 else "clockwise",
                     float(np.sqrt(np.mean(residual ** 2))), len(t))


# ---------------------------------------------------------------- tracks

PIXEL_COLUMNS = ("t_s", "ball_u_px", "ball_v_px", "ball_diameter_px", "truck_confidence",
                 "follower_u_px", "follower_v_px", "follower_confidence")
TRACK_COLUMNS = ("t_s", "truck_x_m", "truck_y_m", "truck_confidence",
                 "follower_x_m", "follower_y_m", "follower_confidence")
BALL_GATE_PX = 40.0
FOLLOWER_GATE_PX = 40.0
TRUCK_BOX_DIAMETERS = (3.0, 1.0, 6.0)
"""The truck's body around its ball, in ball diameters: half-width, above, below (its blob is not the follower)."""


FOLLOWER_SIZE_M = (0.25, 0.17)
"""The follower's length and width (Section III: "25 cm by 17 cm")."""
FOLLOWER_UNION_M = FOLLOWER_SIZE_M[0]
"""Blobs whose chassis-plane points lie this close to the taken one's are fragments of the same car (its centre is
at most half its length from any of its parts)."""
FOLLOWER_MIN_FOOTPRINT = 0.25
"""A follower blob of less than this share of the car's footprint (:func:`footprint_px`) is a fragment whose centre
can be anywhere in the car, e.g. the part the truck leaves in view: not taken. In the 2019 clips the car in view
gives 0.33-1.8 (mostly 0.6-1.3); leftTurnKalman's blind U-turn left fragments of 0.08-0.19, which would have the
car move 0.9-2.6 m/s to or from the sightings next to them (its top speed is 0.55 m/s)."""


def _in_truck_box(blob: detect.Blob, ball: Optional[detect.Blob]) -> bool:
    """Whether ``blob``'s centre is in the truck's body around ``ball`` (its ball, seen or coasting)."""
    if ball is None:
        return False
    half, above, below = (k * ball.size_px for k in TRUCK_BOX_DIAMETERS)
    return abs(blob.u_px - ball.u_px) <= half and ball.v_px - above <= blob.v_px <= ball.v_px + below


def footprint_px(camera: FloorCamera, u_px: float, v_px: float) -> float:
    """The image area (px^2) of the follower's footprint (a square of its area, on its chassis plane) centred
    where the ray of (``u_px``, ``v_px``) meets that plane; NaN above the plane's horizon."""
    centre = camera.to_floor(np.array([[u_px, v_px]], float), FOLLOWER_POINT_HEIGHT_M)[0]
    half = math.sqrt(FOLLOWER_SIZE_M[0] * FOLLOWER_SIZE_M[1]) / 2
    corners = np.array([[centre[0] + dx, centre[1] + dy, FOLLOWER_POINT_HEIGHT_M]
                        for dx, dy in ((-half, -half), (half, -half), (half, half), (-half, half))])
    u, v = camera.project(corners).T
    return float(0.5 * abs(np.dot(u, np.roll(v, 1)) - np.dot(v, np.roll(u, 1))))


def follower_union(blobs: list[detect.Blob], taken: detect.Blob, camera: FloorCamera) -> Optional[detect.Blob]:
    """The union (:func:`detection.union`) of ``taken`` and the ``blobs`` whose points on the follower's chassis
    plane lie within :data:`FOLLOWER_UNION_M` of its point: a car split in two, or its reflection, is one blob;
    None if the union is under :data:`FOLLOWER_MIN_FOOTPRINT` of the car's footprint there (or above the horizon)."""
    points = camera.to_floor(np.array([[b.u_px, b.v_px] for b in [taken, *blobs]], float), FOLLOWER_POINT_HEIGHT_M)
    if not np.all(np.isfinite(points[0])):
        return None
    near = np.hypot(*(points[1:] - points[0]).T) <= FOLLOWER_UNION_M
    whole = detect.union([taken] + [b for b, ok in zip(blobs, near) if ok and b is not taken])
    if whole.size_px ** 2 < FOLLOWER_MIN_FOOTPRINT * footprint_px(camera, whole.u_px, whole.v_px):
        return None
    return whole


def track_pixels(video: str | Path, run: RunCalibration) -> np.ndarray:
    """Per-frame pixel detections (columns :data:`PIXEL_COLUMNS`, NaN where nothing was taken).

    The follower is the union of its fragments (:func:`follower_union`), not a fragment too small to place it,
    never in the truck's box, which stands around the ball's coasting position while the ball is lost (the cars
    pass close in a blind U-turn)."""
    background = detect.median_background(video)
    roi = detect.polygon_mask(background.shape[:2], run.floor_polygon_px)
    ball_track = detect.Tracker(run.ball_start_px, BALL_GATE_PX, run.ball_start_diameter_px)
    follower_track = detect.Tracker(run.follower_start_px, FOLLOWER_GATE_PX)
    rows = []
    for _, t_s, frame in detect.read_frames(video):
        if frame.shape[:2] != background.shape[:2]:
            raise ValueError(f"{video}: frame size changes within the clip")
        foreground = detect.foreground_mask(frame, background, roi)
        ball = ball_track.update(detect.moving_only(detect.ball_candidates(frame, roi), foreground))
        truck = ball if ball is not None else ball_track.estimate()
        blobs = [b for b in detect.foreground_blobs(foreground) if not _in_truck_box(b, truck)]
        follower = follower_track.update(blobs, merge=lambda taken: follower_union(blobs, taken, run.camera))
        row = [t_s]
        row += [ball.u_px, ball.v_px, ball.size_px, ball.confidence] if ball else [math.nan] * 3 + [0.0]
        row += [follower.u_px, follower.v_px, follower.confidence] if follower else [math.nan] * 2 + [0.0]
        rows.append(row)
    return np.array(rows, float)


def floor_tracks(pixels: np.ndarray, camera: FloorCamera, ball_height_m: float = BALL_CENTER_HEIGHT_M) -> np.ndarray:
    """The floor tracks (columns :data:`TRACK_COLUMNS`) of pixel detections through ``camera``.

    The truck is where its ball's ray meets the plane of the ball's centre, ``ball_height_m`` up; the
    follower where its blob centre's ray meets the plane of its chassis.
    """
    truck = camera.to_floor(pixels[:, 1:3], ball_height_m)
    follower = camera.to_floor(pixels[:, 5:7], FOLLOWER_POINT_HEIGHT_M)
    return np.column_stack([pixels[:, 0], truck, pixels[:, 4], follower, pixels[:, 7]])


def write_table(path: str | Path, columns: Sequence[str], rows: np.ndarray) -> Path:
    """A CSV with a header, 4 decimals, empty cells for NaN."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow(["" if not math.isfinite(v) else f"{v:.4f}" for v in row])
    return path


def read_table(path: str | Path, columns: Sequence[str]) -> np.ndarray:
    """The rows of a CSV written by :func:`write_table` (empty cells as NaN)."""
    with Path(path).open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        return np.array([[float(row[c]) if row[c] else math.nan for c in columns] for row in reader], float)


def fit_focal_on_circle(t_s: np.ndarray, ball_px: np.ndarray, diameter_px: np.ndarray,
                        bounds_px: tuple[float, float] = (500.0, 2500.0)) -> tuple[HeightPitchFit, CircleFit]:
    """The focal length that makes the truck's fixed-lock circle round, with the camera's height and pitch.

    At each focal length the height and pitch come from the ball sightings (:func:`fit_height_pitch`); the
    depth of the track scales with the focal length and its width does not, so the circle's RMS residual
    over its radius is least at the true one.
    """
    from scipy.optimize import minimize_scalar

    def solve(focal_px: float) -> tuple[HeightPitchFit, CircleFit]:
        camera_fit = fit_height_pitch(ball_px, diameter_px, focal_px)
        xy = camera_fit.camera.to_floor(ball_px, BALL_CENTER_HEIGHT_M)
        return camera_fit, fit_circle(t_s, xy[:, 0], xy[:, 1])

    def roughness(focal_px: float) -> float:
        circle = solve(focal_px)[1]
        return circle.rms_m / circle.radius_m

    best = minimize_scalar(roughness, bounds=bounds_px, method="bounded", options={"xatol": 1.0})
    return solve(float(best.x))


MOVE_THRESHOLD_M = 0.05
"""The follower has started once it is this far from where it stood (several times the track's jitter)."""
MOVE_FRAMES = 5


def start_of_motion_s(t_s: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, still_until_s: float) -> float:
    """The first time the track leaves its rest position (median before ``still_until_s``) for good.

    "For good": it stays beyond :data:`MOVE_THRESHOLD_M` for :data:`MOVE_FRAMES` sightings in a row.
    """
    ok = np.isfinite(x_m) & np.isfinite(y_m)
    t, x, y = t_s[ok], x_m[ok], y_m[ok]
    rest = t < still_until_s
    if rest.sum() < 3:
        raise ValueError(f"fewer than 3 sightings before {still_until_s} s to find where the car stood")
    away = np.hypot(x - np.median(x[rest]), y - np.median(y[rest])) > MOVE_THRESHOLD_M
    run = 0
    for k in range(len(t)):
        run = run + 1 if away[k] and t[k] >= still_until_s else 0
        if run == MOVE_FRAMES:
            return float(t[k - MOVE_FRAMES + 1])
    raise ValueError("the track never leaves its rest position")


@dataclasses.dataclass(frozen=True)
class Alignment:
    """Video time = log time + ``offset_s``, from the follower-to-ball distance against the logged range."""

    offset_s: float
    spread_s: float
    rms_m: float
    bias_m: float
    frames: int


def align_by_range(tracks: np.ndarray, log_t_s: np.ndarray, log_range_m: np.ndarray, guess_s: float,
                   search_s: float = 1.0, step_s: float = 0.01) -> Alignment:
    """The offset within ``guess_s +- search_s`` where the video's follower-to-truck distance best matches the log.

    The match is the RMS of the difference less its mean (the follower's point is its chassis centre, its
    camera sits ahead of it: a constant); ``spread_s`` is the span of offsets within 10 % of the best RMS.
    ``log_range_m`` is NaN where the car did not see the ball.
    """
    distance = np.hypot(tracks[:, 1] - tracks[:, 4], tracks[:, 2] - tracks[:, 5])
    good = np.isfinite(distance)
    seen = np.isfinite(log_range_m)
    scores = []
    for offset in np.arange(guess_s - search_s, guess_s + search_s + step_s / 2, step_s):
        video = np.interp(log_t_s[seen] + offset, tracks[good, 0], distance[good], left=np.nan, right=np.nan)
        diff = video - log_range_m[seen]
        diff = diff[np.isfinite(diff)]
        if len(diff) >= 10:
            scores.append((float(np.std(diff)), float(offset), float(np.mean(diff)), len(diff)))
    if not scores:
        raise ValueError("the video and the log do not overlap around the guessed offset")
    rms, offset, bias, frames = min(scores)
    near = [o for r, o, _, _ in scores if r <= 1.1 * rms]
    return Alignment(offset, max(near) - min(near), rms, bias, frames)


# ---------------------------------------------------------------- a log-based path against the video

@dataclasses.dataclass(frozen=True)
class PathError:
    """A path in another floor frame against the video's track, after the rigid move that best fits the anchors."""

    rotation_deg: float
    shift_m: tuple[float, float]
    anchor_rms_m: float
    rms_m: float
    max_m: float
    points: int


def rigid_fit(source_xy: np.ndarray, target_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrix R and shift t that minimise |R source + t - target| (Kabsch, no reflection, no scale)."""
    src_mean, dst_mean = source_xy.mean(axis=0), target_xy.mean(axis=0)
    u, _, vt = np.linalg.svd((source_xy - src_mean).T @ (target_xy - dst_mean))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, d]) @ u.T
    return rotation, dst_mean - rotation @ src_mean


def _at_video_times(t_s: np.ndarray, xy: np.ndarray, video_t_s: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(video_t_s, t_s, xy[:, k], left=np.nan, right=np.nan) for k in (0, 1)])


@dataclasses.dataclass(frozen=True)
class FollowerFit:
    """A follower's log-frame path moved rigidly onto the video's follower track (Kabsch)."""

    rotation: np.ndarray
    shift: np.ndarray
    rms_m: float
    """RMS distance to the video's follower after the move, over ``frames`` video frames."""
    frames: int
    moved_xy: np.ndarray
    """(video frames, 2): the moved path at the video's times (NaN outside the log)."""


def follower_fit(tracks: np.ndarray, offset_s: float, anchor_t_s: np.ndarray, anchor_xy: np.ndarray) -> FollowerFit:
    """Move ``anchor_xy`` (the follower at log times ``anchor_t_s``) rigidly onto the video's follower track;
    log time plus ``offset_s`` is video time."""
    anchors = _at_video_times(anchor_t_s + offset_s, anchor_xy, tracks[:, 0])
    use = np.all(np.isfinite(anchors), axis=1) & np.isfinite(tracks[:, 4]) & np.isfinite(tracks[:, 5])
    if use.sum() < 3:
        raise ValueError("fewer than 3 frames where both the video and the log place the follower")
    rotation, shift = rigid_fit(anchors[use], tracks[use, 4:6])
    moved = anchors @ rotation.T + shift
    rms = float(np.sqrt(np.mean(np.sum((moved[use] - tracks[use, 4:6]) ** 2, axis=1))))
    return FollowerFit(rotation, shift, rms, int(use.sum()), moved)


def travel_direction_deg(t_s: np.ndarray, xy: np.ndarray, start_s: float, stop_s: float) -> float:
    """Direction of travel (deg, counter-clockwise from +x) of a path over ``[start_s, stop_s]``: the principal
    axis of its points, pointed from the first to the last; NaN with fewer than 3 points or no motion."""
    inside = (t_s >= start_s - 1e-9) & (t_s <= stop_s + 1e-9) & np.all(np.isfinite(xy), axis=1)  # clock rounding
    points = xy[inside]
    if len(points) < 3 or np.allclose(points, points[0]):
        return math.nan
    axis = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2][0]
    if axis @ (points[-1] - points[0]) < 0:
        axis = -axis
    return math.degrees(math.atan2(axis[1], axis[0]))


@dataclasses.dataclass(frozen=True)
class TurnCheck:
    """A follower's log-frame path against the video's: its fit and its turn over the run."""

    fit: FollowerFit
    windows_s: tuple[tuple[float, float], tuple[float, float]]
    """The first and the last stretch (log time) whose directions of travel give the turn."""
    path_turn_deg: float
    video_turn_deg: float
    """Taken within 180 deg of the path's (two directions of travel do not count whole revolutions)."""


def _nearest_turn_deg(change_deg: float, near_deg: float) -> float:
    """``change_deg`` plus the whole revolutions that bring it nearest ``near_deg``."""
    return change_deg + 360.0 * round((near_deg - change_deg) / 360.0)


def turn_against_video(tracks: np.ndarray, offset_s: float, t_s: np.ndarray, xy: np.ndarray, heading_deg: np.ndarray,
                       window_s: float = 0.8, skip_s: float = 0.4) -> TurnCheck:
    """How far a follower's path (``xy`` and unwrapped ``heading_deg`` at log times ``t_s``) turns from its first
    stretch to its last, and how far the video's follower turns between the same times: the change of the
    direction of travel over ``window_s`` from ``skip_s`` after the log's start (the follower gets going) to
    ``window_s`` ending ``skip_s / 2`` before its end, the revolutions counted by ``heading_deg``."""
    t_s = np.asarray(t_s, dtype=float)
    windows = ((t_s[0] + skip_s, t_s[0] + skip_s + window_s), (t_s[-1] - skip_s / 2 - window_s, t_s[-1] - skip_s / 2))
    inside = [(t_s >= w[0]) & (t_s <= w[1]) for w in windows]
    if not all(i.any() for i in inside):
        raise ValueError(f"the log is too short for two stretches of {window_s:g} s")
    headings = [float(np.mean(heading_deg[i])) for i in inside]
    path = [travel_direction_deg(t_s, xy, *w) for w in windows]
    video_t = tracks[:, 0] - offset_s
    video = [travel_direction_deg(video_t, tracks[:, 4:6], *w) for w in windows]
    path_turn = _nearest_turn_deg(path[1] - path[0], headings[1] - headings[0])
    video_turn = _nearest_turn_deg(video[1] - video[0], path_turn)
    return TurnCheck(follower_fit(tracks, offset_s, t_s, xy), windows, path_turn, video_turn)


def path_error(tracks: np.ndarray, offset_s: float, anchor_t_s: np.ndarray, anchor_xy: np.ndarray,
               path_t_s: np.ndarray, path_xy: np.ndarray) -> PathError:
    """The error of ``path_xy`` (log time ``path_t_s``, any floor frame) against the video's truck track.

    The frames are tied by the follower: ``anchor_xy`` (its log-frame positions at log times ``anchor_t_s``)
    is moved rigidly onto the video's follower track (``follower_fit``), and the same move is applied to the
    path. Log time plus ``offset_s`` is video time.
    """
    video_t = tracks[:, 0]
    fit = follower_fit(tracks, offset_s, anchor_t_s, anchor_xy)
    rotation, shift = fit.rotation, fit.shift
    path = _at_video_times(path_t_s + offset_s, path_xy, video_t) @ rotation.T + shift
    both = np.all(np.isfinite(path), axis=1) & np.isfinite(tracks[:, 1]) & np.isfinite(tracks[:, 2])
    if both.sum() < 3:
        raise ValueError("fewer than 3 frames where both the video and the path place the truck")
    error = np.hypot(*(path[both] - tracks[both, 1:3]).T)
    return PathError(math.degrees(math.atan2(rotation[1, 0], rotation[0, 0])), (float(shift[0]), float(shift[1])),
                     fit.rms_m, float(np.sqrt(np.mean(error ** 2))), float(error.max()), int(both.sum()))
