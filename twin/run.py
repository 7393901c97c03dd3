"""The closed loop: the twin's camera feeds ``controller.Follower``, its duties drive the motors.

Per frame: the physics (2 ms steps) runs to the frame's capture time and the leader's
driver covers the same time; the truck and the sheet, which touch nothing, are put in
place; the camera renders the frame; ``Follower.step`` turns it into duties, which
reach the motors ``CameraConfig.latency_s`` later through the actuators' ``delay``.
Each frame gives one telemetry row: the controller's columns plus the ground truth.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional

import numpy as np

from controller.follower import Command, Follower
from controller.params import Params, preset
from controller.telemetry import TelemetryWriter, records_to_columns
from twin.camera import CameraConfig, FrameClock, OnboardCamera
from twin.faults import FAULT_COLUMNS, FaultConfig, FaultInjector
from twin.look import LookConfig, apply_look
from twin.physics_params import FollowerPhysics
from twin.scenarios import Scenario
from twin.leader import LeaderDriver, TruckSpec
from twin.physics import TwinPhysics
from twin.summary import summarize

TRUTH_COLUMNS = ("true_range_m", "true_angle_deg", "follower_x_m", "follower_y_m", "follower_yaw_deg",
                 "leader_x_m", "leader_y_m", "leader_yaw_deg", "sheet_raised")
"""Ground truth written after the controller's columns, at each frame's capture time."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that decides a run; the same config and seed give the same telemetry bytes."""

    scenario: Scenario
    params: Params = field(default_factory=lambda: preset("paper"))
    camera: CameraConfig = field(default_factory=CameraConfig)
    seed: int = 0
    duration_s: Optional[float] = None
    """Simulated time; the scenario's own when None."""
    save_frames: bool = False
    physics: Optional[FollowerPhysics] = None
    """The follower's physical parameters (a params file's ``[twin]`` table); the model's own when None."""
    look: LookConfig = field(default_factory=LookConfig)
    """The room's light and the ball's colour (``twin.look``)."""
    faults: FaultConfig = field(default_factory=FaultConfig)
    """What goes wrong (``twin.faults``); a run with faults has the ``FAULT_COLUMNS`` too."""

    @property
    def run_duration_s(self) -> float:
        duration = self.scenario.duration_s if self.duration_s is None else self.duration_s
        if not duration > 0:
            raise ValueError(f"duration_s: must be > 0, got {duration!r}")
        self.faults.check_times(duration)
        return duration

    @property
    def telemetry_extra_columns(self) -> tuple[str, ...]:
        """The columns after the controller's: the truth, and the faults' when there are any."""
        return TRUTH_COLUMNS + (FAULT_COLUMNS if self.faults.active else ())


@dataclass
class RunResult:
    summary: dict
    columns: dict[str, np.ndarray]
    frames: Optional[np.ndarray] = None
    """(N, H, W, 3) uint8 when ``save_frames``."""
    masks: Optional[np.ndarray] = None
    """(N, H, W) bool target masks when ``save_frames``."""


class ClosedLoop:
    """The twin and the controller, stepped frame by frame."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        scenario = config.scenario
        world = replace(scenario.world, ball=config.params.perception.color)
        if config.physics is not None:
            world = replace(world, physics=config.physics)
        self.physics = TwinPhysics.from_world(world, own_model=config.look.active)  # the cached model stays as built
        if config.look.active:
            apply_look(self.physics.model.ptr, config.look)
        self.physics.reset()
        self.physics.place_follower(scenario.follower_start)
        self.physics.place_leader(scenario.leader_start)
        self.physics.set_command_latency(config.camera.latency_s)
        self.driver = LeaderDriver(TruckSpec.from_physics(self.physics), scenario.leader_start)
        clock_seed, noise_seed, fault_seed = np.random.SeedSequence(config.seed).spawn(3)
        self.faults = (FaultInjector(config.faults, np.random.default_rng(fault_seed), config.camera.latency_s,
                                     self.physics.numeric("follower/battery_emf_v"))
                       if config.faults.active else None)
        self.clock = FrameClock(config.camera.rate_hz, config.camera.jitter_s, np.random.default_rng(clock_seed))
        self.camera = OnboardCamera(self.physics.model.ptr, config.camera, np.random.default_rng(noise_seed))
        self.follower = Follower(config.params, keep_mask=config.save_frames)
        self.timestep_s = float(self.physics.model.opt.timestep)
        self.step_index = 0
        self.t_prev_s = 0.0

    @property
    def t_s(self) -> float:
        return self.step_index * self.timestep_s

    def _advance_to(self, step: int) -> None:
        scenario, physics = self.config.scenario, self.physics
        n = step - self.step_index
        self.driver.step(scenario.command_at, self.t_s, n * self.timestep_s)
        physics.advance(n)
        self.step_index = step
        physics.place_leader(self.driver.pose)
        raised = scenario.sheet_raised(self.t_s)
        if raised:  # the sheet goes where the camera and the ball are now
            physics.sync_kinematics()
        physics.hold_sheet(raised)
        physics.sync_kinematics()

    def next_capture_s(self) -> float:
        """The capture time of the next frame the camera delivers."""
        if self.faults is None:
            return self.clock.next_s()
        return self.faults.next_capture_s(self.clock.next_s, self.config.run_duration_s)

    def frame(self, t_capture_s: float) -> tuple[Command, dict, np.ndarray]:
        """Run to ``t_capture_s`` and close the loop once: (command, truth, frame)."""
        self._advance_to(round(t_capture_s / self.timestep_s))
        t_s = self.t_s
        image = self.camera.capture(self.physics.data.ptr, t_s - self.t_prev_s)
        command = self.follower.step(image, t_s)
        duties = (command.duty_left, command.duty_right)
        if self.faults is not None:
            duties = self.faults.command(self.physics, t_s, *duties)
        self.physics.set_duties(*duties)
        self.t_prev_s = t_s
        return command, self._truth(t_s), image

    def _truth(self, t_s: float) -> dict:
        range_m, angle_deg = self.physics.true_range_angle()
        follower, leader = self.physics.follower_pose(), self.physics.leader_pose()
        return {
            "true_range_m": range_m, "true_angle_deg": angle_deg,
            "follower_x_m": follower.x_m, "follower_y_m": follower.y_m, "follower_yaw_deg": follower.yaw_deg,
            "leader_x_m": leader.x_m, "leader_y_m": leader.y_m, "leader_yaw_deg": leader.yaw_deg,
            "sheet_raised": self.config.scenario.sheet_raised(t_s),
            **(self.faults.row() if self.faults is not None else {}),
        }

    def close(self) -> None:
        self.camera.close()


def _json_ready(summary: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}


@dataclass
class _Recording:
    """What a run keeps per frame."""

    records: list = field(default_factory=list)
    truths: list = field(default_factory=list)
    images: list = field(default_factory=list)
    masks: list = field(default_factory=list)

    def add(self, command: Command, truth: dict, image: np.ndarray, keep_frames: bool) -> None:
        self.records.append(command.record)
        self.truths.append(truth)
        if keep_frames:
            self.images.append(image)
            mask = command.detection.mask
            self.masks.append(np.zeros(image.shape[:2], bool) if mask is None else mask)

    def columns(self) -> dict[str, np.ndarray]:
        columns = records_to_columns(self.records)
        columns.update({c: np.array([t[c] for t in self.truths]) for c in self.truths[0]})
        return columns


def _loop(config: RunConfig, loop: ClosedLoop, writer: Optional[TelemetryWriter], progress: bool) -> _Recording:
    duration_s = config.run_duration_s
    recording = _Recording()
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=round(duration_s, 2), unit="sim s", desc=config.scenario.name, leave=False)
    try:
        t_capture_s = loop.next_capture_s()
        while t_capture_s <= duration_s:
            command, truth, image = loop.frame(t_capture_s)
            t_capture_s = loop.next_capture_s()
            recording.add(command, truth, image, config.save_frames)
            if writer is not None:
                writer.write(command.record, truth)
            if bar is not None:
                bar.update(round(loop.t_s - bar.n, 2))
    finally:
        if bar is not None:
            bar.close()
    if not recording.records:
        raise ValueError(f"duration_s: {duration_s!r} s is shorter than the first frame interval")
    return recording


def run(config: RunConfig, out_dir: Optional[Path] = None, *, progress: bool = False) -> RunResult:
    """Run the closed loop; with ``out_dir`` write telemetry.csv, summary.json (and frames.npz).

    ``wall_s`` and ``realtime_factor`` time the loop itself, after the world is built.
    """
    duration_s = config.run_duration_s
    loop = ClosedLoop(config)
    writer = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        writer = TelemetryWriter(out_dir / "telemetry.csv", config.telemetry_extra_columns, flush_every_row=False)
    start = time.perf_counter()
    try:
        recording = _loop(config, loop, writer, progress)
    finally:
        wall_s = time.perf_counter() - start
        loop.close()
        if writer is not None:
            writer.close()
    columns = recording.columns()
    summary = {
        "scenario": config.scenario.name,
        "kalman": config.params.tracker.enabled,
        "seed": config.seed,
        "duration_s": duration_s,
        "frames": len(recording.records),
        "camera_hz": config.camera.rate_hz,
        "ball": config.params.perception.color,
        "desired_range_m": config.params.steering.desired_range_m,
        **summarize(columns, config.params.steering.desired_range_m),
        "wall_s": wall_s,
        "realtime_factor": duration_s / wall_s,
    }
    frames = np.stack(recording.images) if recording.images else None
    masks = np.stack(recording.masks) if recording.masks else None
    if out_dir is not None:
        (out_dir / "summary.json").write_text(json.dumps(_json_ready(summary), indent=2) + "\n")
        if frames is not None:  # the layout of shared/data/real_runs/*/frames.npz
            np.savez_compressed(out_dir / "frames.npz", camera=frames, mask=masks, frame=columns["frame"])
    return RunResult(summary, columns, frames, masks)
