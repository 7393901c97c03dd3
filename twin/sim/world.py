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

from controller.tomlfile import brief
from models import MODELS_DIR
from twin.sim.chassis_params import ChassisParams, apply_chassis, model_chassis, parse_follower
from twin.sim.mjcf_schema import ensure_dcmotor
from twin.sim.room import ROOM_XML

TRUCK_XML = MODELS_DIR / "leader" / "truck.xml"
BALLS = ("yellow", "green")
PHYSICS = {"default": {}, "fast": {"timestep": 0.004, "solver": "Newton"}}
"""Each physics option's ``<option>`` attributes over ``room.xml``'s. ``fast``: a 4 ms step, and Newton, which
converges in fewer iterations than CG at 4 ms: half the time per simulated second or less, Section III's open-loop
speeds and spins within 1 % (``python -m benchmarks.env``, ``docs/twin.md``)."""


@dataclass(frozen=True)
class WorldOptions:
    """What the scene contains besides the two cars and the room."""

    ball: str = "yellow"
    """The fiducial on the truck: the 7 cm ``yellow`` ball or the 6.3 cm ``green`` one (Section III)."""
    penlight: bool = False
    """The LED penlight against the ball (Fig. 2)."""
    confusers: bool = False
    """Yellowish objects in the room that are not the ball."""
    marker: bool = False
    """The ArUco cube under the ball (Section VII, ``controller.marker``): the ball sits on it, 1.8 cm higher."""
    chassis: ChassisParams = field(default_factory=model_chassis)
    """The follower's battery, driver, motors, gearbox friction and tyres (``twin.sim.chassis_params``)."""
    physics: str = "default"
    """How MuJoCo steps: ``default`` (``models/arena/room.xml``'s option) or ``fast`` (``PHYSICS``)."""

    def __post_init__(self) -> None:
        if self.ball not in BALLS:
            raise ValueError(f"ball: must be one of {list(BALLS)}, got {self.ball!r}")
        check_physics(self.physics)


def check_physics(physics: str) -> None:
    """``ValueError`` naming ``physics`` unless it is one of ``PHYSICS``."""
    if not isinstance(physics, str) or physics not in PHYSICS:
        raise ValueError(f"physics: must be one of {list(PHYSICS)}, got {brief(physics)}")


@functools.lru_cache(maxsize=1)
def camera_and_ball_offsets_m() -> tuple[float, float]:
    """How far the onboard camera sits ahead of the follower's origin, and the ball's centre behind the
    truck's, along their headings: read from ``follower.xml`` and ``truck.xml``."""
    camera = parse_follower().find("camera", "onboard")
    ball = mjcf.from_path(str(TRUCK_XML)).find("site", "ball_center")
    return float(camera.pos[0]), float(-ball.pos[0])


@functools.lru_cache(maxsize=1)
def marker_offset_m() -> float:
    """How far the marker cube's centre sits ahead of the truck's origin along its heading (negative: behind),
    read from ``truck.xml``."""
    return float(mjcf.from_path(str(TRUCK_XML)).find("body", "marker").pos[0])


def _remove(model: mjcf.RootElement, namespace: str, name: str) -> None:
    model.find(namespace, name).remove()


def _mount_marker(truck: mjcf.RootElement) -> None:
    """Put the ball on the marker cube: the roll cage gives way, the ball (its site, the penlight) rises."""
    _remove(truck, "geom", "cab")
    cube = truck.find("geom", "marker_cube")
    top_m = truck.find("body", "marker").pos[2] + cube.size[2]
    balls = [ball for ball in (truck.find("geom", f"ball_{colour}") for colour in BALLS) if ball is not None]
    raise_m = top_m - (balls[0].pos[2] - balls[0].size[0])  # the ball's bottom onto the cube's top
    for element in (truck.find("site", "ball_center"), *balls, truck.find("body", "penlight")):
        if element is not None:
            element.pos = element.pos + [0.0, 0.0, raise_m]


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
    if options.marker:
        _mount_marker(truck)
    else:
        for namespace, name in (("body", "marker"), ("material", "marker_paper"), ("texture", "marker_cube")):
            _remove(truck, namespace, name)

    for name, value in PHYSICS[options.physics].items():
        setattr(room.option, name, value)
    _remove(follower, "joint", "root")
    room.attach(follower).add("freejoint", name="root")
    room.attach(truck).mocap = "true"
    return room
