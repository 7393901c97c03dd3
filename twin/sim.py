"""Physics of the twin: duties to motor volts, the truck's driver, named accessors.

``TwinPhysics`` is a dm_control ``Physics`` with accessors in the dm_control-suite style
(``physics.follower_pose()``, ``physics.true_range_angle()``). The follower moves only
through its four ``dcmotor`` actuators: each step, ``twin.drive`` turns the two duties, the
battery, the L293D and the motors' back-EMF into their terminal volts (Section III), and
nothing sets its velocity. The truck is kinematic: ``LeaderDriver`` turns binary
throttle and steering pulses into its pose, as the toy's thumb-driven controls did
(Section III, VII), and the truck's mocap frame is put there.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np
from dm_control import mjcf

from twin.drive import DriveState, Supply, terminal_volts
from twin.pose import ORIGIN, LeaderCommand, Pose2D
from twin.world import WorldOptions, build_world

LEFT_MOTORS = ("follower/motor_fl", "follower/motor_rl")
RIGHT_MOTORS = ("follower/motor_fr", "follower/motor_rr")
MOTORS = LEFT_MOTORS + RIGHT_MOTORS
CAMERA = "follower/onboard"
BALL_SITE = "truck/ball_center"
SHEET_BODY = "sheet"
SHEET_GAP_M = 0.12
"""The raised sheet hangs this far in front of the ball, towards the follower's camera."""
_PARKED = np.array([0.0, 0.0, -1.0])


def _yaw_deg(quat: np.ndarray) -> float:
    w, x, y, z = quat
    return math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def _yaw_quat(yaw_rad: float) -> np.ndarray:
    return np.array([math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)])


class TwinPhysics(mjcf.Physics):
    """The composed world of ``twin.world`` with named accessors.

    >>> physics = TwinPhysics.from_world()
    >>> physics.place_follower(Pose2D(0.0, 0.0, 0.0)); physics.follower_pose().x_m
    0.0
    """

    @classmethod
    def from_world(cls, options: WorldOptions = WorldOptions()) -> "TwinPhysics":
        """Compile the room with both cars."""
        return cls.from_mjcf_model(build_world(options))

    # ------------------------------------------------------------ names -> indices, once
    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        index = mujoco.mj_name2id(self.model.ptr, kind, name)
        if index < 0:
            raise KeyError(f"the model has no {kind.name[6:].lower()} named {name!r}")
        return index

    @property
    def _index(self) -> "_Index":
        index = self.__dict__.get("_cached_index")
        if index is None:
            index = self.__dict__["_cached_index"] = _Index.of(self)
        return index

    def numeric(self, name: str) -> float:
        """A ``<custom><numeric>`` value of the model, e.g. ``follower/bridge_drop_v``."""
        index = self._id(mujoco.mjtObj.mjOBJ_NUMERIC, name)
        return float(self.model.ptr.numeric_data[self.model.ptr.numeric_adr[index]])

    @property
    def _drive(self) -> "_Drive":
        drive = self.__dict__.get("_cached_drive")
        if drive is None:
            drive = self.__dict__["_cached_drive"] = _Drive()
        return drive

    # ------------------------------------------------------------ time
    def reset(self, keyframe_id: int | None = None) -> None:
        """Reset the simulation, the motors stopped and no command pending."""
        super().reset(keyframe_id)
        self._drive.restart()

    def advance(self, nstep: int) -> None:
        """Step the physics ``nstep`` times (``timestep`` each, 2 ms), the drive's volts set before each step."""
        m, d, index, drive = self.model.ptr, self.data.ptr, self._index, self._drive
        qvel, ctrl, pending = d.qvel, d.ctrl, drive.pending
        with self.check_invalid_state():
            for _ in range(max(nstep, 0)):
                while pending and pending[0][0] <= drive.step:
                    drive.duties = pending.popleft()[1]
                back_emf = [k * qvel[dof] for k, dof in zip(index.motor_k, index.wheel_dofs)]
                volts = terminal_volts(index.supply, index.motor_r, drive.duties, back_emf, drive.state)
                for ctrl_adr, v in zip(index.motor_ctrl, volts):
                    ctrl[ctrl_adr] = v
                mujoco.mj_step(m, d)
                drive.step += 1

    def drive_state(self) -> DriveState:
        """Bus voltage and battery current after the last step."""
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

    def follower_speed_mps(self) -> float:
        """Forward speed of the chassis (velocimeter x)."""
        return float(self.data.ptr.sensordata[self._index.velocimeter])

    def follower_yaw_rate_dps(self) -> float:
        """Yaw rate of the chassis, counter-clockwise positive (gyro z)."""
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
        """Delay every later motor command by ``latency_s`` (rounded to whole 2 ms steps)."""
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
    def hold_sheet(self, raised: bool) -> None:
        """Raise the black sheet between the camera and the ball, or park it under the floor."""
        d, mocap = self.data.ptr, self._index.sheet_mocap
        if not raised:
            d.mocap_pos[mocap] = _PARKED
            return
        ball, cam = self.ball_position(), self.camera_position()
        towards = cam[:2] - ball[:2]
        towards /= max(np.linalg.norm(towards), 1e-9)
        d.mocap_pos[mocap] = (*(ball[:2] + SHEET_GAP_M * towards), ball[2])
        d.mocap_quat[mocap] = _yaw_quat(math.atan2(towards[1], towards[0]))


MAX_LATENCY_S = 1.0
"""Longest command latency ``set_command_latency`` accepts."""


@dataclass
class _Drive:
    """The motors' command state: duties in force, commands on their way, the circuit's readings."""

    step: int = 0
    latency_steps: int = 0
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
    truck_mocap: int
    sheet_mocap: int
    velocimeter: int
    gyro: int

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
            truck_mocap=int(m.body_mocapid[m.body_rootid[find(obj.mjOBJ_BODY, "truck/truck")]]),
            sheet_mocap=int(m.body_mocapid[find(obj.mjOBJ_BODY, SHEET_BODY)]),
            velocimeter=int(m.sensor_adr[find(obj.mjOBJ_SENSOR, "follower/chassis_velocity")]),
            gyro=int(m.sensor_adr[find(obj.mjOBJ_SENSOR, "follower/chassis_gyro")]),
        )


# ---------------------------------------------------------------- the truck's driver

@dataclass(frozen=True)
class TruckSpec:
    """The toy truck's drive, from ``models/leader/truck.xml``'s custom numerics."""

    top_speed_mps: float
    drive_timeconst_s: float
    steer_deg: float
    wheelbase_m: float
    throttle_pulse_hz: float
    steer_pulse_hz: float
    servo_timeconst_s: float

    @classmethod
    def from_physics(cls, physics: TwinPhysics) -> "TruckSpec":
        names = cls.__dataclass_fields__
        return cls(**{name: physics.numeric(f"truck/{name}") for name in names})


def _on_time_s(t_s: float, hz: float, fraction: float) -> float:
    """Time a pulse train (on for the first ``fraction`` of each ``1/hz`` period) has been on by ``t_s``."""
    periods = t_s * hz
    return (math.floor(periods) * fraction + min(periods % 1.0, fraction)) / hz


def _pulse_share(t_s: float, dt_s: float, hz: float, fraction: float) -> float:
    """Share of [t_s, t_s + dt_s] during which the pulse train is on."""
    return (_on_time_s(t_s + dt_s, hz, fraction) - _on_time_s(t_s, hz, fraction)) / dt_s


class LeaderDriver:
    """Binary throttle (forward, off, back) and binary steering (left, straight, right).

    The speed follows the throttle with a first-order lag (``drive_timeconst_s``), the
    steering angle follows the servo command with ``servo_timeconst_s``, and the truck
    moves as a kinematic bicycle. A mean speed or turn is reached by pulsing, as the
    2019 driver had to (Section VII).
    """

    SUBSTEP_S = 0.01
    """Integration step; the pulses are averaged exactly over each step."""

    def __init__(self, spec: TruckSpec, pose: Pose2D) -> None:
        self.spec = spec
        self.x_m, self.y_m, self.yaw_rad = pose.x_m, pose.y_m, math.radians(pose.yaw_deg)
        self.speed_mps = 0.0
        self.steer_rad = 0.0

    @property
    def pose(self) -> Pose2D:
        return Pose2D(self.x_m, self.y_m, math.degrees(self.yaw_rad))

    def _controls(self, command: LeaderCommand, t_s: float, dt_s: float) -> tuple[float, float]:
        """Mean throttle (-1..1) and steering angle over [t_s, t_s + dt_s] of the pulsed controls."""
        spec = self.spec
        fraction = min(abs(command.speed_mps) / spec.top_speed_mps, 1.0)
        throttle = math.copysign(_pulse_share(t_s, dt_s, spec.throttle_pulse_hz, fraction), command.speed_mps)
        max_steer = math.radians(spec.steer_deg)
        curvature = 0.0 if math.isinf(command.turn_radius_m) else 1.0 / command.turn_radius_m
        steer_fraction = min(abs(curvature) * spec.wheelbase_m / math.tan(max_steer), 1.0)
        share = _pulse_share(t_s, dt_s, spec.steer_pulse_hz, steer_fraction)
        return throttle, math.copysign(share, curvature) * max_steer

    def step(self, program: Callable[[float], LeaderCommand], t_s: float, dt_s: float) -> None:
        """Advance from ``t_s`` by ``dt_s``, following ``program(t) -> LeaderCommand``."""
        spec = self.spec
        n = max(1, round(dt_s / self.SUBSTEP_S))
        h = dt_s / n
        for i in range(n):
            t = t_s + i * h
            throttle, steer = self._controls(program(t), t, h)
            self.speed_mps += (throttle * spec.top_speed_mps - self.speed_mps) * min(h / spec.drive_timeconst_s, 1.0)
            self.steer_rad += (steer - self.steer_rad) * min(h / spec.servo_timeconst_s, 1.0)
            yaw_rate = self.speed_mps * math.tan(self.steer_rad) / spec.wheelbase_m
            self.x_m += self.speed_mps * math.cos(self.yaw_rad) * h
            self.y_m += self.speed_mps * math.sin(self.yaw_rad) * h
            self.yaw_rad += yaw_rate * h


# ---------------------------------------------------------------- open-loop measurement

@dataclass(frozen=True)
class Motion:
    """Steady open-loop motion of the follower under fixed duties (Section III's measurements)."""

    speed_mps: float
    """Speed of the chassis' centre over the measuring window."""
    yaw_rate_dps: float
    """Mean yaw rate, counter-clockwise positive."""
    bumped: bool = False
    """The bumper was found touching a wall or the furniture (checked at the start and end of each
    twentieth of the window): the numbers are not free motion."""

    @property
    def turn_radius_m(self) -> float:
        """Radius of the centre's path, positive turning left (counter-clockwise), ``inf`` straight."""
        yaw_rate = math.radians(self.yaw_rate_dps)
        return math.inf if abs(yaw_rate) < 1e-9 else self.speed_mps / yaw_rate




def measure_motion(physics: TwinPhysics, duty_left: float, duty_right: float,
                   *, settle_s: float = 1.5, measure_s: float = 2.0, start: Pose2D = ORIGIN) -> Motion:
    """Start from rest at ``start``, hold the duties, and measure after ``settle_s`` for ``measure_s``."""
    physics.reset()
    physics.place_leader(Pose2D(-2.5, -2.0, 0.0))
    physics.place_follower(start)
    physics.set_command_latency(0.0)
    physics.set_duties(duty_left, duty_right)
    dt = physics.model.opt.timestep
    physics.advance(round(settle_s / dt))
    bumped = physics.follower_bumped()
    first, yaws, path_m = physics.follower_pose(), [], 0.0
    previous = first
    chunks = 20
    chunk_steps = max(1, round(measure_s / dt / chunks))
    measured_s = chunks * chunk_steps * dt  # what was simulated, not what was asked for
    for _ in range(chunks):
        physics.advance(chunk_steps)
        pose = physics.follower_pose()
        path_m += math.hypot(pose.x_m - previous.x_m, pose.y_m - previous.y_m)
        yaws.append(pose.yaw_deg)
        bumped = bumped or physics.follower_bumped()
        previous = pose
    turned_deg = float(np.rad2deg(np.unwrap(np.deg2rad([first.yaw_deg] + yaws)))[-1] - first.yaw_deg)
    return Motion(path_m / measured_s, turned_deg / measured_s, bumped)
