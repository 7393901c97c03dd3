"""Compose the room, the follower and the truck into one scene with ``dm_control.mjcf``.

The arena is the root model (it carries the world's options, lights and floor); the
follower and the truck are attached under their model names, so every element is
addressed as ``follower/...`` or ``truck/...``, the same names ``models/scene.xml``
gives them. The follower's free joint moves to its attachment frame, where MuJoCo
requires it; the truck's frame is a mocap body, moved by ``twin.sim.leader.LeaderDriver``.
The follower's physical parameters (``WorldOptions.chassis``, the ``[twin]`` table of a
params file) are written into its MJCF before it is attached.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

from dm_control import mjcf

from models import MODELS_DIR
from twin.sim.chassis_params import ChassisParams, apply_chassis, model_chassis, parse_follower
from twin.sim.mjcf_schema import ensure_dcmotor
from twin.sim.room import ROOM_XML

TRUCK_XML = MODELS_DIR / "leader" / "truck.xml"
BALLS = ("yellow", "green")


@dataclass(frozen=True)
class WorldOptions:
    """What the scene contains besides the two cars and the room."""

    ball: str = "yellow"
    """The fiducial on the truck: the 7 cm ``yellow`` ball or the 6.3 cm ``green`` one (Section III)."""
    penlight: bool = False
    """The LED penlight against the ball (Fig. 2)."""
    confusers: bool = False
    """Yellowish objects in the room that are not the ball."""
    chassis: ChassisParams = field(default_factory=model_chassis)
    """The follower's battery, driver, motors, gearbox friction and tyres (``twin.sim.chassis_params``)."""

    def __post_init__(self) -> None:
        if self.ball not in BALLS:
            raise ValueError(f"ball: must be one of {list(BALLS)}, got {self.ball!r}")


@functools.lru_cache(maxsize=1)
def camera_and_ball_offsets_m() -> tuple[float, float]:
    """How far the onboard camera sits ahead of the follower's origin, and the ball's centre behind the
    truck's, along their headings: read from ``follower.xml`` and ``truck.xml``."""
    camera = parse_follower().find("camera", "onboard")
    ball = mjcf.from_path(str(TRUCK_XML)).find("site", "ball_center")
    return float(camera.pos[0]), float(-ball.pos[0])


def _remove(model: mjcf.RootElement, namespace: str, name: str) -> None:
    model.find(namespace, name).remove()


def build_world(options: WorldOptions = WorldOptions()) -> mjcf.RootElement:
    """The MJCF of the room with both cars attached (not compiled)."""
    ensure_dcmotor()
    room = mjcf.from_path(str(ROOM_XML))
    follower = parse_follower()
    apply_chassis(follower, options.chassis)
    truck = mjcf.from_path(str(TRUCK_XML))

    if not options.confusers:
        _remove(room, "body", "confusers")
    _remove(truck, "geom", "ball_green" if options.ball == "yellow" else "ball_yellow")
    if not options.penlight:
        _remove(truck, "body", "penlight")

    _remove(follower, "joint", "root")
    room.attach(follower).add("freejoint", name="root")
    room.attach(truck).mocap = "true"
    return room
