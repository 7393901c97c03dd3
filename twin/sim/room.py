"""The room's floor as numbers, read from its MJCF (``models/arena/room.xml``): where a car or the truck can be.

Plain Python (xml.etree, no MuJoCo), so that the readers of scenario files and leader paths and the
commands' options check a place without loading the physics.
"""
from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from typing import Optional

import numpy as np

from models import MODELS_DIR

ROOM_XML = MODELS_DIR / "arena" / "room.xml"


def _floor_half_m() -> tuple[float, float]:
    """Half the floor plane's length along x and along y, m (its ``size``; the walls stand on its edges)."""
    floor = ElementTree.parse(ROOM_XML).getroot().find(".//geom[@name='floor']")
    half_x_m, half_y_m = (float(v) for v in floor.get("size").split()[:2])
    return half_x_m, half_y_m


ROOM_HALF_M = _floor_half_m()
"""(x, y) half extents of the floor, m: the room is |x| <= ROOM_HALF_M[0], |y| <= ROOM_HALF_M[1] about the origin."""
ROOM_TEXT = f"the room's floor, |x| <= {ROOM_HALF_M[0]:g} m and |y| <= {ROOM_HALF_M[1]:g} m (models/arena/room.xml)"


def first_off_floor(x_m: np.ndarray, y_m: np.ndarray) -> Optional[int]:
    """The index of the first point not on the floor (NaN is not on it), or None when all are."""
    on = (np.abs(np.asarray(x_m, float)) <= ROOM_HALF_M[0]) & (np.abs(np.asarray(y_m, float)) <= ROOM_HALF_M[1])
    return None if on.all() else int(np.argmin(on))


def check_on_floor(x_m: float, y_m: float, what: str) -> None:
    """``ValueError`` naming ``what`` when (``x_m``, ``y_m``) is not on the room's floor."""
    if first_off_floor(np.array([x_m]), np.array([y_m])) is not None:
        raise ValueError(f"{what}: ({x_m:g}, {y_m:g}) m is outside {ROOM_TEXT}")
