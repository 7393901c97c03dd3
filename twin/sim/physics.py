"""The twin's physics: the composed world with named accessors, duties to motor volts.

``TwinPhysics`` is a dm_control ``Physics`` with accessors in the dm_control-suite style
(``physics.follower_pose()``, ``physics.true_range_angle()``). The follower moves only
through its four ``dcmotor`` actuators: every ``SUPPLY_BLOCK_S`` (10 ms), ``twin.sim.supply``
turns the two duties, the battery, the L293D and the motors' back-EMF into their terminal
volts (Section III), and nothing sets its velocity. The truck is a mocap body: its driver
(``twin.sim.leader``) says where it is, ``place_leader`` puts it there.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Optional, Protocol

import mujoco
import numpy as np
from dm_control import mjcf

from twin.sim.pose import MAX_LATENCY_S, Pose2D
from twin.sim.supply import DriveState, Supply, terminal_volts
from twin.sim.world import BALLS, WorldOptions, build_world

LEFT_MOTORS = ("follower/motor_fl", "follower/motor_rl")
RIGHT_MOTORS = ("follower/motor_fr", "follower/motor_rr")
MOTORS = LEFT_MOTORS + RIGHT_MOTORS
CAMERA = "follower/onboard"
BALL_SITE = "truck/ball_center"
SHEET_BODY = "sheet"
SHEET_GAP_M = 0.12
"""The raised sheet hangs this far in front of the ball, towards the follower's camera."""
SHEET_GEOM = "sheet"
_PARKED = np.array([0.0, 0.0, -1.0])
BALL_GEOMS = tuple(f"truck/ball_{colour}" for colour in BALLS)
"""The fiducial balls; ``twin.sim.world`` leaves one of them in the model."""


class SheetSchedule(Protocol):
    """Where a moving sheet's leading edge is (``twin.scenario.scenario_types.Scenario.sheet_edge_m``)."""

    def sheet_edge_m(self, t_s: float, reach_m: float, half_width_m: float) -> Optional[float]:
        """The edge across the line of sight at ``t_s`` (``TwinPhysics.hold_sheet``), None when it hides no ball."""


def _ball_radius_m(model: mujoco.MjModel) -> float:
    """The radius of the ball in place."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name) for name in BALL_GEOMS]
    found = [i for i in ids if i >= 0]
    if len(found) != 1:
        raise ValueError(f"the model must hold one of the balls {', '.join(BALL_GEOMS)}, found {len(found)}")
    return float(model.geom_size[found[0], 0])


def _yaw_deg(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def _yaw_quat(yaw_rad: float) -> np.ndarray:
    return np.array([math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)])


class TwinPhysics(mjcf.Physics):
    """The composed world of ``twin.sim.world`` with named accessors.

    >>> physics = TwinPhysics.from_world()
    >>> physics.place_follower(Pose2D(0.0, 0.0, 0.0)); physics.follower_pose().x_m
    0.0
    """

    @classmethod
    def from_world(cls, options: WorldOptions = WorldOptions(), *, own_model: bool = False) -> "TwinPhysics":
        """The room with both cars, at rest: fresh data on the model compiled for ``options``.

        The last ``WORLD_CACHE_SIZE`` worlds compiled in this process are kept, so the runs of a
        sweep compile each world once; their ``MjModel`` is shared (treat ``physics.model`` as
        read-only), unless ``own_model`` asks for a copy that may be changed (``twin.scenario.room_look``).
        """
        key = (cls, options)
        template = _WORLDS.pop(key, None)
        if template is None:
            template = cls.from_mjcf_model(build_world(options))
            while len(_WORLDS) >= WORLD_CACHE_SIZE:
                _WORLDS.pop(next(iter(_WORLDS)))
        _WORLDS[key] = template  # the most recently used last
        return template.copy(share_model=not own_model)

    # ------------------------------------------------------------ names -> indices, once
    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        index = mujoco.mj_name2id(self.model.ptr, kind, name)
        if index < 0:
            raise KeyError(f"the model has no {kind.name[6:].lower()} named {name!r}")
        return index

    def _reload_from_data(self, data) -> None:
        """dm_control's constructor and ``copy``: also the index of the named elements and a stopped drive."""
        super()._reload_from_data(data)
        self._index = _Index.of(self)
        self._drive = _Drive(block_steps=max(1, round(SUPPLY_BLOCK_S / self.model.opt.timestep)))

    def numeric(self, name: str) -> float:
        """A ``<custom><numeric>`` value of the model, e.g. ``follower/bridge_drop_v``."""
        index = self._id(mujoco.mjtObj.mjOBJ_NUMERIC, name)
        return float(self.model.ptr.numeric_data[self.model.ptr.numeric_adr[index]])

    # ------------------------------------------------------------ time
    def reset(self, keyframe_id: int | None = None) -> None:
        """Reset the simulation, the motors stopped and no command pending."""
        super().reset(keyframe_id)
        self._drive.restart()

    def advance(self, nstep: int) -> None:
        """Step the physics ``nstep`` times (the model's ``timestep`` each: 2 ms, 4 ms with ``physics="fast"``).

        MuJoCo steps natively in blocks of up to ``supply_block_steps`` steps; before each block
        ``twin.sim.supply`` solves the supply for the wheels' speeds then and holds the motors' volts
        for the block. A block ends where a pending command takes effect, so the latency stays
        exact to the step.
        """
        m, d, drive = self.model.ptr, self.data.ptr, self._drive
        pending, end = drive.pending, drive.step + max(nstep, 0)
        with self.check_invalid_state():
            while drive.step < end:
                while pending and pending[0][0] <= drive.step:
                    drive.duties = pending.popleft()[1]
                stop = min(end, drive.step + drive.block_steps, pending[0][0] if pending else end)
                self._apply_supply()
                mujoco.mj_step(m, d, stop - drive.step)
                drive.step = stop

    def _apply_supply(self) -> None:
        """Set the motors' terminal volts from the duties in force and the wheels' speeds now."""
        index, drive, d = self._index, self._drive, self.data.ptr
        qvel, ctrl = d.qvel, d.ctrl
        back_emf = [k * qvel[dof] for k, dof in zip(index.motor_k, index.wheel_dofs)]
        volts = terminal_volts(index.supply, index.motor_r, drive.duties, back_emf, drive.state)
        for ctrl_adr, v in zip(index.motor_ctrl, volts):
            ctrl[ctrl_adr] = v

    @property
    def supply_block_steps(self) -> int:
        """Steps between two solves of the supply: ``SUPPLY_BLOCK_S`` in whole steps, unless set."""
        return self._drive.block_steps

    def set_supply_block_steps(self, steps: int) -> None:
        """Solve the supply every ``steps`` steps (1: before every step, the stepping before blocks)."""
        if steps < 1:
            raise ValueError(f"steps: must be >= 1, got {steps!r}")
        self._drive.block_steps = int(steps)

    def set_battery_emf_v(self, emf_v: float) -> None:
        """The battery's EMF from the next step on (a draining battery, ``twin.scenario.faults``)."""
        index = self._index
        self._index = replace(index, supply=replace(index.supply, battery_emf_v=float(emf_v)))

    def drive_state(self) -> DriveState:
        """Bus voltage and battery current at the last solve of the supply (``advance``)."""
        return self._drive.state

    def sync_kinematics(self) -> None:
        """Bring positions, cameras and lights to the current state (for rendering and truth)."""
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)
        mujoco.mj_camlight(self.model.ptr, self.data.ptr)

    # ------------------------------------------------------------ the follower
    def follower_pose(self) -> Pose2D:
        """The chassis' position and heading on the floor."""
        a = self._index.free_qpos
        q = self.data.ptr.qpos
        return Pose2D(float(q[a]), float(q[a + 1]), _yaw_deg(q[a + 3:a + 7]))

    def place_follower(self, pose: Pose2D) -> None:
        """Put the follower at rest on the floor at ``pose``."""
        d, a, v = self.data.ptr, self._index.free_qpos, self._index.free_dof
        d.qpos[a:a + 3] = (pose.x_m, pose.y_m, self.model.ptr.qpos0[a + 2])  # resting height
        d.qpos[a + 3:a + 7] = _yaw_quat(math.radians(pose.yaw_deg))
        d.qvel[v:v + 6] = 0.0
        self.sync_kinematics()

    def follower_yaw_rate_dps(self) -> float:
        """Yaw rate of the chassis, counter-clockwise positive (its gyro's z)."""
        return math.degrees(self.data.ptr.sensordata[self._index.gyro + 2])

    def follower_bumped(self) -> bool:
        """The follower's bumper touches a wall or the furniture now."""
        d, bumper = self.data.ptr, self._index.bumper
        return any(bumper in (c.geom1, c.geom2) for c in d.contact[:d.ncon])

    def set_duties(self, duty_left: float, duty_right: float) -> None:
        """PWM duties of the left and right wheels, clipped to [0, 1]; they reach the motors after the latency."""
        duties = tuple(min(max(float(d), 0.0), 1.0) for d in (duty_left, duty_right))
        drive = self._drive
        drive.pending.append((drive.step + drive.latency_steps, (duties[0], duties[0], duties[1], duties[1])))

    def set_command_latency(self, latency_s: float) -> None:
        """Delay every later motor command by ``latency_s`` (rounded to whole steps of the model's ``timestep``)."""
        if not (math.isfinite(latency_s) and 0.0 <= latency_s <= MAX_LATENCY_S):
            raise ValueError(f"latency_s: must be in [0, {MAX_LATENCY_S:g}] s, got {latency_s!r}")
        self._drive.latency_steps = round(latency_s / self.model.opt.timestep)

    # ------------------------------------------------------------ camera and ball
    def camera_position(self) -> np.ndarray:
        """World position of the onboard camera."""
        return self.data.ptr.cam_xpos[self._index.camera].copy()

    def ball_position(self) -> np.ndarray:
        """World position of the ball's centre."""
        return self.data.ptr.site_xpos[self._index.ball].copy()

    def true_range_angle(self) -> tuple[float, float]:
        """Range (m) from the camera to the ball's centre and its azimuth, clockwise (Eq. 2)."""
        d, cam = self.data.ptr, self._index.camera
        offset = d.site_xpos[self._index.ball] - d.cam_xpos[cam]
        axes = d.cam_xmat[cam].reshape(3, 3)  # columns: image right, image up, backwards
        right, forward = offset @ axes[:, 0], -(offset @ axes[:, 2])
        return float(np.linalg.norm(offset)), math.degrees(math.atan2(right, forward))

    # ------------------------------------------------------------ the truck
    def leader_pose(self) -> Pose2D:
        """The truck's position and heading on the floor."""
        mocap, d = self._index.truck_mocap, self.data.ptr
        x, y, _ = d.mocap_pos[mocap]
        return Pose2D(float(x), float(y), _yaw_deg(d.mocap_quat[mocap]))

    def place_leader(self, pose: Pose2D) -> None:
        """Put the truck at ``pose`` (it touches nothing, so only rendering and truth see it)."""
        mocap, d = self._index.truck_mocap, self.data.ptr
        d.mocap_pos[mocap] = (pose.x_m, pose.y_m, 0.0)
        d.mocap_quat[mocap] = _yaw_quat(math.radians(pose.yaw_deg))

    def place_ball(self, range_m: float, angle_deg: float) -> None:
        """Put the truck, facing the follower's way, with its ball ``range_m`` ahead of the camera on the
        floor plan at ``angle_deg`` clockwise (a measured placement, Section III); kinematics synced."""
        heading_deg = self.follower_pose().yaw_deg
        self.place_leader(Pose2D(0.0, 0.0, heading_deg))
        self.sync_kinematics()
        ball_offset = self.ball_position()[:2]  # from the truck's origin
        bearing = math.radians(heading_deg - angle_deg)
        target = self.camera_position()[:2] + range_m * np.array([math.cos(bearing), math.sin(bearing)])
        self.place_leader(Pose2D(*(target - ball_offset), heading_deg))
        self.sync_kinematics()

    # ------------------------------------------------------------ the sheet
    def hold_sheet(self, raised: bool, edge_m: Optional[float] = None) -> None:
        """Raise the black sheet between the camera and the ball, or park it under the floor.

        ``edge_m``: its leading edge (the left one, seen from the camera) that far to the camera's right of
        the line of sight, in the sheet's plane, the sheet slid in from that side; None: centred on it.
        """
        d, mocap = self.data.ptr, self._index.sheet_mocap
        if not raised:
            d.mocap_pos[mocap] = _PARKED
            return
        ball, cam = self.ball_position(), self.camera_position()
        towards = cam[:2] - ball[:2]
        towards /= max(np.linalg.norm(towards), 1e-9)
        centre = ball[:2] + SHEET_GAP_M * towards
        if edge_m is not None:  # the camera's right: the line of sight (-towards) turned clockwise
            centre = centre + (edge_m + self.sheet_half_width_m()) * np.array([-towards[1], towards[0]])
        d.mocap_pos[mocap] = (*centre, ball[2])
        d.mocap_quat[mocap] = _yaw_quat(math.atan2(towards[1], towards[0]))

    def sheet_half_width_m(self) -> float:
        """Half the sheet's width across the line of sight (``room.xml``'s box)."""
        return float(self.model.ptr.geom_size[self._index.sheet_geom, 1])

    def sheet_reach_m(self) -> float:
        """Half the width of the ball's silhouette in the sheet's plane, seen from the camera: the sheet's
        leading edge hides all of the ball from ``-reach`` on, none of it up to ``+reach`` (``hold_sheet``)."""
        ball, cam = self.ball_position(), self.camera_position()
        flat_m, range_m = float(np.linalg.norm((cam - ball)[:2])), float(np.linalg.norm(cam - ball))
        radius_m = self._index.ball_radius_m
        tangent = radius_m / math.sqrt(max(range_m ** 2 - radius_m ** 2, 1e-12))  # tan of the silhouette's half-angle
        return tangent * range_m * max(flat_m - SHEET_GAP_M, 0.0) / max(flat_m, 1e-9)

    def slide_sheet(self, schedule: SheetSchedule, t_s: float) -> None:
        """The sheet moving at ``t_s`` (``schedule.sheet_edge_m``), parked while it hides no part of the ball."""
        edge_m = schedule.sheet_edge_m(t_s, self.sheet_reach_m(), self.sheet_half_width_m())
        self.hold_sheet(edge_m is not None, edge_m)

    def sheet_raised(self) -> bool:
        """Whether the sheet is up (``hold_sheet``), not parked under the floor."""
        return bool(self.data.ptr.mocap_pos[self._index.sheet_mocap, 2] != _PARKED[2])


WORLD_CACHE_SIZE = 8
"""Compiled worlds ``TwinPhysics.from_world`` keeps in one process."""
_WORLDS: dict[tuple[type, WorldOptions], TwinPhysics] = {}


def is_shared_model(model: mujoco.MjModel) -> bool:
    """Whether ``model`` is the compiled model of a world ``TwinPhysics.from_world`` keeps, which later
    runs share (not a look's own copy, nor a world dropped from the cache)."""
    return any(template.model.ptr is model for template in _WORLDS.values())


SUPPLY_BLOCK_S = 0.010
"""Simulated time between solves of the supply (``TwinPhysics.advance``), in whole steps of the model: 5 of the
default 2 ms, 2 of the fast physics' 4 ms (``twin.sim.world.PHYSICS``)."""
SUPPLY_BLOCK_STEPS = 5
"""``SUPPLY_BLOCK_S`` in steps of ``room.xml``'s 2 ms: the default physics' steps between solves."""


@dataclass
class _Drive:
    """The motors' command state: duties in force, commands on their way, the circuit's readings."""

    step: int = 0
    latency_steps: int = 0
    block_steps: int = SUPPLY_BLOCK_STEPS
    """Steps MuJoCo takes natively between two solves of the supply."""
    duties: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    """One duty per motor, in ``MOTORS`` order."""
    pending: deque = field(default_factory=deque)
    """(step at which it applies, duties) in order."""
    state: DriveState = field(default_factory=DriveState)

    def restart(self) -> None:
        self.step, self.duties, self.state = 0, (0.0, 0.0, 0.0, 0.0), DriveState()
        self.pending.clear()


@dataclass(frozen=True)
class _Index:
    """Model indices of the named elements ``TwinPhysics`` uses."""

    free_qpos: int
    free_dof: int
    motor_ctrl: list[int]
    """Control address of each motor, in ``MOTORS`` order."""
    wheel_dofs: list[int]
    motor_k: list[float]
    """Back-EMF constant of each motor (``dcmotor`` gain parameters: R, K)."""
    motor_r: float
    supply: Supply
    camera: int
    ball: int
    bumper: int
    gyro: int
    """First sensordata entry of the chassis gyro."""
    truck_mocap: int
    sheet_mocap: int
    sheet_geom: int
    ball_radius_m: float
    """The ball in place (yellow or green, ``twin.sim.world``)."""

    @classmethod
    def of(cls, physics: TwinPhysics) -> "_Index":
        m, obj, find = physics.model.ptr, mujoco.mjtObj, physics._id
        free_joint = m.body_jntadr[m.body_rootid[find(obj.mjOBJ_BODY, "follower/chassis")]]
        motors = [find(obj.mjOBJ_ACTUATOR, a) for a in MOTORS]
        resistances = {float(m.actuator_gainprm[a, 0]) for a in motors}
        if len(resistances) != 1:
            raise ValueError(f"the follower's motors must share one resistance, got {sorted(resistances)}")
        return cls(
            free_qpos=int(m.jnt_qposadr[free_joint]),
            free_dof=int(m.jnt_dofadr[free_joint]),
            motor_ctrl=[int(m.actuator_ctrladr[a]) for a in motors],
            wheel_dofs=[int(m.jnt_dofadr[m.actuator_trnid[a, 0]]) for a in motors],
            motor_k=[float(m.actuator_gainprm[a, 1]) for a in motors],
            motor_r=resistances.pop(),
            supply=Supply(physics.numeric("follower/battery_emf_v"), physics.numeric("follower/battery_resistance_ohm"),
                          physics.numeric("follower/bridge_drop_v"), bool(physics.numeric("follower/pwm_on_enable"))),
            camera=find(obj.mjOBJ_CAMERA, CAMERA),
            ball=find(obj.mjOBJ_SITE, BALL_SITE),
            bumper=find(obj.mjOBJ_GEOM, "follower/bumper"),
            gyro=int(m.sensor_adr[find(obj.mjOBJ_SENSOR, "follower/chassis_gyro")]),
            truck_mocap=int(m.body_mocapid[m.body_rootid[find(obj.mjOBJ_BODY, "truck/truck")]]),
            sheet_mocap=int(m.body_mocapid[find(obj.mjOBJ_BODY, SHEET_BODY)]),
            sheet_geom=find(obj.mjOBJ_GEOM, SHEET_GEOM),
            ball_radius_m=_ball_radius_m(m),
        )
