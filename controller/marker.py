"""The ArUco cube on the truck: its faces' images, and the truck's range, bearing and heading from one frame.

Section VII's fiducial of reference [7]: a cube under the ball whose four sides carry markers of
``MARKER_DICTIONARY``. ``detect_marker`` finds them with ``cv2.aruco.ArucoDetector``, takes the
corners through the lens model's inverse (``controller.lens``) and solves the pose with ``cv2.solvePnP``:
two sides seen as one rigid cube, one side by IPPE (square), whose two mirror poses are told apart by the
neighbouring side's square where the image shows it. The id says which side is seen, so the pose gives
the cube's centre and the truck's heading. OpenCV is imported inside the functions (the car has it).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from controller.lens import Lens
from controller.perception import check_frame

MARKER_DICTIONARY = "DICT_4X4_50"
"""The ``cv2.aruco`` dictionary of the cube's markers: 4x4 bits, 50 ids (the smallest cells for a tiny marker)."""
FACE_IDS: dict[str, int] = {"back": 0, "left": 1, "front": 2, "right": 3}
"""The marker id on each side of the cube, as the truck sees its sides (left: the truck's left)."""
FACE_NORMAL_DEG: dict[str, float] = {"back": 180.0, "left": 90.0, "front": 0.0, "right": -90.0}
"""Each side's outward normal, counter-clockwise from the truck's forward direction, seen from above."""
CUBE_SIZE_M = 0.06
"""Edge of the cube (``marker_cube`` in ``models/leader/truck.xml``)."""
MARKER_SIZE_M = 0.05
"""Edge of the black square of each marker, centred on its face in a white quiet zone of 5 mm."""
FACE_TEXTURE_PX = 144
"""Pixels across one face's texture (20 px per marker cell of 5/6 cm: sharp at any range the camera sees)."""
DETECT_WIDTH_PX = 320
"""Frames narrower than this are enlarged (bicubic, by a whole factor) before detection: the detector then finds
the marker in 6 instead of 3 of 10 frames at 0.4 m at 80x60, and in 10 instead of 6 at 0.6 m at 160x120."""
MIN_RAY_COS = math.cos(math.radians(80.0))
"""A marker with a corner further than 80 deg off the optical axis (the corners of a 160 deg fisheye's image) is
not used: the pose takes the rays' x/z and y/z, which run away towards 90 deg."""
NEIGHBOUR_AREA_RATIO = 3.0
"""A quad the detector rejected stands for a neighbouring side's marker (``detect_marker``'s choice between a
single side's two poses) when its centre lies where the pose puts that marker and its area is within this
factor of the marker's there (noise quads of 1-6 % of it are common close up)."""


@dataclass(frozen=True)
class MarkerPose:
    """The truck seen through its marker cube, in the camera's horizontal plane."""

    marker_id: int
    """The id of the largest side seen."""
    range_m: float
    """Horizontal distance from the camera to the cube's centre."""
    bearing_deg: float
    """Azimuth of the cube's centre, clockwise (to the right) from the optical axis, as Eq. 13's angle."""
    heading_deg: float
    """The truck's heading relative to the camera's, counter-clockwise seen from above (0: driving away)."""
    corners_px: np.ndarray
    """(4, 2) pixel corners of that face's marker, in ArUco order (its top-left first, clockwise)."""
    faces_seen: int = 1
    """How many sides the pose comes from: two fix the heading; one leaves it two ways (``heading_alt_deg``)."""
    heading_alt_deg: Optional[float] = None
    """With one side seen, the heading of the square's mirror pose (IPPE's second solution), which fits the
    corners nearly as well when the marker is small: a tracker's prediction picks between the two."""


def face_image(marker_id: int, size_px: int = FACE_TEXTURE_PX) -> np.ndarray:
    """One side of the cube: the marker ``marker_id``'s black square centred on white, (size_px, size_px) uint8."""
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, MARKER_DICTIONARY))
    marker_px = round(size_px * MARKER_SIZE_M / CUBE_SIZE_M)
    margin = (size_px - marker_px) // 2
    face = np.full((size_px, size_px), 255, np.uint8)
    face[margin:margin + marker_px, margin:margin + marker_px] = cv2.aruco.generateImageMarker(
        dictionary, marker_id, marker_px, borderBits=1)
    return face


def face_texture_path(folder: Path, face: str) -> Path:
    """Where the texture of side ``face`` lives in a model folder."""
    return Path(folder) / f"marker_{face}.png"


def write_face_textures(folder: Path) -> list[Path]:
    """Write the four sides' PNG textures into ``folder`` (``models/leader``); returns their paths."""
    import cv2

    paths = []
    for face, marker_id in FACE_IDS.items():
        path = face_texture_path(folder, face)
        if not cv2.imwrite(str(path), face_image(marker_id)):
            raise ValueError(f"{path}: could not write the marker texture")
        paths.append(path)
    return paths


ID_FACES: dict[int, str] = {marker_id: face for face, marker_id in FACE_IDS.items()}
"""Which side of the cube each marker id is on."""


def face_axes(face: str) -> np.ndarray:
    """(3, 3) columns: side ``face``'s marker right, up and outward axes in the cube's frame (x forward, y left,
    z up), as a viewer outside that side sees them."""
    normal_rad = math.radians(FACE_NORMAL_DEG[face])
    outward = np.array([math.cos(normal_rad), math.sin(normal_rad), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    return np.stack([np.cross(up, outward), up, outward], axis=1)


def marker_square_m(marker_size_m: float) -> np.ndarray:
    """(4, 3) corners of a marker in its own frame (x right, y up, z out of the face), in ArUco's order."""
    half = marker_size_m / 2.0
    return np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]])


def face_corners_m(face: str, marker_size_m: float = MARKER_SIZE_M, cube_size_m: float = CUBE_SIZE_M) -> np.ndarray:
    """(4, 3) corners of side ``face``'s marker in the cube's frame, in ArUco's order."""
    axes = face_axes(face)
    return 0.5 * cube_size_m * axes[:, 2] + marker_square_m(marker_size_m) @ axes.T


@functools.lru_cache(maxsize=1)
def aruco_detector() -> Callable[[np.ndarray], tuple]:
    """ArUco's ``detectMarkers(image) -> (corners, ids, rejected)``: ``cv2.aruco.ArucoDetector``'s (OpenCV >= 4.7),
    else the function ``cv2.aruco.detectMarkers`` of OpenCV 4.6 (Raspberry Pi OS Bookworm's ``python3-opencv``)."""
    import cv2

    aruco = getattr(cv2, "aruco", None)
    if aruco is None or not (hasattr(aruco, "ArucoDetector") or hasattr(aruco, "detectMarkers")):
        raise ValueError(f"OpenCV {cv2.__version__} has no cv2.aruco detector: the marker needs OpenCV >= 4.6 "
                         "with its aruco module (docs/car.md)")
    dictionary = aruco.getPredefinedDictionary(getattr(aruco, MARKER_DICTIONARY))
    if hasattr(aruco, "ArucoDetector"):
        parameters = aruco.DetectorParameters()
        parameters.cornerRefinementMethod = aruco.CORNER_REFINE_SUBPIX
        return aruco.ArucoDetector(dictionary, parameters).detectMarkers
    parameters = aruco.DetectorParameters_create()
    parameters.cornerRefinementMethod = aruco.CORNER_REFINE_SUBPIX
    return functools.partial(aruco.detectMarkers, dictionary=dictionary, parameters=parameters)


def _cube_poses(faces: list[tuple[np.ndarray, str]], marker_size_m: float,
                cube_size_m: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The cube's rotation (its axes as columns) and centre in the camera's frame from its faces' normalised
    corners (x/z, y/z): several faces as one rigid body (SQPnP); one face by IPPE, whose two poses (a
    square seen small is as good tilted either way) both come back, the one that fits better first."""
    import cv2

    if len(faces) > 1:
        corners = np.concatenate([face_corners_m(face, marker_size_m, cube_size_m) for _, face in faces])
        image = np.concatenate([normalised for normalised, _ in faces])
        _, rvec, tvec = cv2.solvePnP(corners, image, np.eye(3), None, flags=cv2.SOLVEPNP_SQPNP)
        return [(cv2.Rodrigues(rvec)[0], tvec.ravel())]
    normalised, face = faces[0]
    _, rvecs, tvecs, _ = cv2.solvePnPGeneric(marker_square_m(marker_size_m), normalised, np.eye(3), None,
                                             flags=cv2.SOLVEPNP_IPPE_SQUARE)
    poses = []
    for rvec, tvec in zip(rvecs, tvecs):
        face_rotation = cv2.Rodrigues(rvec)[0]
        poses.append((face_rotation @ face_axes(face).T, tvec.ravel() - 0.5 * cube_size_m * face_rotation[:, 2]))
    return poses


def _heading_deg(rotation: np.ndarray) -> float:
    forward = rotation[:, 0]  # the truck's forward axis; counter-clockwise from the optical axis is towards -x
    return math.degrees(math.atan2(-forward[0], forward[2]))


def _quad_areas_px(quads_px: np.ndarray) -> np.ndarray:
    """Areas of (N, 4, 2) quads (the shoelace formula)."""
    x, y = quads_px[..., 0], quads_px[..., 1]
    return 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1))


def _inside_convex(quad_px: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    """Which of (N, 2) points lie inside the convex (4, 2) quad: on the same side of all its edges."""
    edges = np.roll(quad_px, -1, axis=0) - quad_px
    to_points = points_px[:, None, :] - quad_px[None, :, :]
    cross = edges[None, :, 0] * to_points[..., 1] - edges[None, :, 1] * to_points[..., 0]
    return np.all(cross >= 0.0, axis=1) | np.all(cross <= 0.0, axis=1)


def _neighbour_support(pose: tuple[np.ndarray, np.ndarray], seen_face: str, candidate_areas_px: np.ndarray,
                       candidate_centres_px: np.ndarray, lens: Lens, frame_size_px: tuple[int, int],
                       marker_size_m: float, cube_size_m: float) -> int:
    """How many of the quads the detector rejected (their (N,) areas and (N, 2) centres) lie where ``pose`` puts a
    neighbouring side's marker turned towards the camera: a side seen too obliquely to decode still shows its black
    square as a quad."""
    if len(candidate_areas_px) == 0:
        return 0
    rotation, centre = pose
    count = 0
    for face in FACE_IDS:
        outward = rotation @ face_axes(face)[:, 2]
        if face == seen_face or outward @ (centre + 0.5 * cube_size_m * outward) >= 0.0:
            continue
        quad = lens.project(face_corners_m(face, marker_size_m, cube_size_m) @ rotation.T + centre, *frame_size_px)
        if not np.all(np.isfinite(quad)):
            continue
        ratio = candidate_areas_px / max(float(_quad_areas_px(quad[None])[0]), 1e-9)
        alike = (1.0 / NEIGHBOUR_AREA_RATIO <= ratio) & (ratio <= NEIGHBOUR_AREA_RATIO)
        count += int(np.sum(alike & _inside_convex(quad, candidate_centres_px)))
    return count


def detect_marker(frame: np.ndarray, lens: Lens, marker_size_m: float = MARKER_SIZE_M,
                  cube_size_m: float = CUBE_SIZE_M) -> Optional[MarkerPose]:
    """The truck's pose from the cube's visible faces in an RGB (or grey) frame; None if no face is seen.

    Args:
        frame: (H, W, 3) RGB or (H, W) grey uint8 image.
        lens: the camera's lens (``controller.lens``): the corners go through its inverse.
        marker_size_m: edge of a marker's black square.
        cube_size_m: edge of the cube.
    """
    import cv2

    if not (isinstance(frame, np.ndarray) and frame.ndim == 2 and frame.dtype == np.uint8 and frame.size):
        check_frame(frame)  # not a grey image: an RGB one or a ValueError naming what it is
    if not 0.0 < marker_size_m < cube_size_m:
        raise ValueError(f"marker_size_m, cube_size_m: need 0 < marker < cube, got {marker_size_m!r}, {cube_size_m!r}")
    grey = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    scale = max(1, -(-DETECT_WIDTH_PX // grey.shape[1]))
    enlarged = grey if scale == 1 else cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    corners, ids, rejected = aruco_detector()(enlarged)
    if ids is None:
        return None

    def in_frame(quad: np.ndarray) -> np.ndarray:  # back to the frame's pixel centres
        return (quad.reshape(4, 2).astype(float) + 0.5) / scale - 0.5

    seen = {int(i): in_frame(c) for c, i in zip(corners, ids.ravel()) if int(i) in ID_FACES}
    if not seen:
        return None
    frame_size_px = (grey.shape[1], grey.shape[0])
    faces = []
    for marker_id, corners_px in list(seen.items()):
        rays = lens.unproject(corners_px, *frame_size_px)
        if np.any(rays[:, 2] < MIN_RAY_COS):
            del seen[marker_id]
            continue
        faces.append((rays[:, :2] / rays[:, 2:3], ID_FACES[marker_id]))
    if not faces:
        return None
    poses = _cube_poses(faces, marker_size_m, cube_size_m)
    if len(poses) > 1:  # one side: the pose under whose neighbouring side the image shows a quad, else the better fit
        candidates_px = np.array([in_frame(quad) for quad in rejected]).reshape(-1, 4, 2)
        areas_px, centres_px = _quad_areas_px(candidates_px), candidates_px.mean(axis=1)  # once for every pose
        support = [_neighbour_support(pose, faces[0][1], areas_px, centres_px, lens, frame_size_px, marker_size_m,
                                      cube_size_m) for pose in poses]
        poses = [poses[k] for k in sorted(range(len(poses)), key=lambda k: -support[k])]
    rotation, centre = poses[0]
    largest = max(seen, key=lambda marker_id: float(_quad_areas_px(seen[marker_id])))
    return MarkerPose(largest, float(math.hypot(centre[0], centre[2])), math.degrees(math.atan2(centre[0], centre[2])),
                      _heading_deg(rotation), seen[largest], len(seen),
                      _heading_deg(poses[1][0]) if len(poses) > 1 else None)
