"""The closed loop: the twin's camera feeds ``controller.Follower``, its duties drive the motors.

Per frame: the physics (steps of the model's timestep, 2 ms) runs to the frame's capture time and the leader's
driver covers the same time; the truck and the sheet, which touch nothing, are put in
place; the camera renders the frame; ``Follower.step`` turns it into duties, which
reach the motors ``CameraConfig.latency_s`` later through the twin's command queue. A frame delivered in a
pair (``CameraConfig.pair_lag_s``) is rendered at its capture time; the controller gets it, with its clock,
and its duties go out, at its delivery time.
Each frame gives one telemetry row: the controller's columns plus the ground truth.

``run`` writes the run folder, which ``controller.runfolder`` locks and marks incomplete until
every file is in place (``twin.viz.run_outputs.run_and_write`` adds the figure and the video).
"""
from __future__ import annotations

import json
import math
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import IO, Any, Callable, Mapping, Optional, Protocol

import numpy as np

from controller.follower import Follower
from controller.interface import Command, Controller
from controller.loader import BUILT_IN, ControllerSpec, build, resolve
from controller.params import Params, preset
from controller.runfolder import RunFolder
from controller.runlog import NPZ_NAME, write_frames
from controller.safety_layer import SafeController
from controller.telemetry import COLUMN_DTYPES, TelemetryRecord, TelemetryWriter
from twin.run_summary import summarize
from twin.scenario.faults import FAULT_COLUMNS, FaultConfig, FaultInjector
from twin.scenario.room_look import LookConfig, apply_look
from twin.scenario.scenario_types import Scenario
from twin.sim.chassis_params import ChassisParams, params_text
from twin.sim.leader import DRIVERS, PathDriver, TruckSpec
from twin.sim.leader_config import LeaderConfig
from twin.sim.limits import check_duration_s
from twin.sim.onboard_camera import CameraConfig, FrameClock, LoggedClock, OnboardCamera
from twin.sim.physics import TwinPhysics
from twin.sim.world import WorldOptions, check_physics

TRUTH_COLUMNS = ("true_range_m", "true_angle_deg", "follower_x_m", "follower_y_m", "follower_yaw_deg",
                 "leader_x_m", "leader_y_m", "leader_yaw_deg", "sheet_raised")
"""Ground truth written after the controller's columns, at each frame's capture time."""
PAIR_COLUMNS = ("capture_t_s",)
"""A run with paired frames (``CameraConfig.pair_lag_s``) has them after the truth: when each frame was captured
(``t_s`` is its delivery)."""
RUN_OUTPUTS = ("telemetry.csv", "summary.json", "params.toml", "frames.npz", "range_angle.png", "run.mp4",
               "index.html")
"""Every file a run writes into its folder: a rerun clears them all first, and no other file."""


class FrameObserver(Protocol):
    """What watches a run (``twin.viz.live_view``: the web viewer); it may only read what it is given."""

    def start(self, physics: TwinPhysics) -> None:
        """Once, before the first frame and outside the loop's timing (the world is built and placed)."""

    def __call__(self, physics: TwinPhysics, command: Command, truth: dict, image: np.ndarray) -> None:
        """Once per frame, after the controller's step: the physics, the command, the truth and the frame."""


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
    chassis: Optional[ChassisParams] = None
    """The follower's physical parameters (a params file's ``[twin]`` table); the model's own when None."""
    preset_name: Optional[str] = None
    """The preset ``params`` started from, recorded in summary.json (it does not change the run)."""
    params_path: Optional[Path] = None
    """The params file layered on the preset, recorded in summary.json (it does not change the run)."""
    look: LookConfig = field(default_factory=LookConfig)
    """The room's light and the ball's colour (``twin.scenario.room_look``)."""
    faults: FaultConfig = field(default_factory=FaultConfig)
    """What goes wrong (``twin.scenario.faults``); a run with faults has the ``FAULT_COLUMNS`` too."""
    frame_times_s: Optional[tuple[float, ...]] = None
    """Capture at these times (a re-enacted run's logged ones) instead of the camera's clock."""
    controller: Optional[str] = None
    """``module:factory`` or ``path/to/file.py:factory`` (``controller.loader``);
    the built-in ``Follower`` when None."""
    leader: LeaderConfig = field(default_factory=LeaderConfig)
    """The truck's drive and marker (``twin.sim.leader_config``); a scenario's recorded path still moves it."""
    physics: str = "default"
    """How MuJoCo steps (``twin.sim.world.PHYSICS``): ``default``, or ``fast`` (a 4 ms Newton step)."""

    def __post_init__(self) -> None:
        check_physics(self.physics)  # before any world is built or folder written

    @property
    def run_duration_s(self) -> float:
        duration = check_duration_s(self.scenario.duration_s if self.duration_s is None else self.duration_s)
        self.run_faults.check_times(duration)
        return duration

    @property
    def run_faults(self) -> FaultConfig:
        """The run's faults: its own when it has any, else its scenario's."""
        if self.faults.active or self.scenario.faults is None:
            return self.faults
        return self.scenario.faults

    @property
    def telemetry_extra_columns(self) -> tuple[str, ...]:
        """The columns after the controller's: the truth, and the faults' when there are any."""
        return (TRUTH_COLUMNS + (PAIR_COLUMNS if self.camera.pair_lag_s else ())
                + (FAULT_COLUMNS if self.run_faults.active else ()))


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
        world = replace(scenario.world or WorldOptions(), ball=config.params.perception.color)
        if config.chassis is not None:
            world = replace(world, chassis=config.chassis)
        if config.leader.marker:
            world = replace(world, marker=True)
        if config.physics != "default":
            world = replace(world, physics=config.physics)
        self.physics = TwinPhysics.from_world(world, own_model=config.look.active)  # the cached model stays as built
        if config.look.active:
            apply_look(self.physics.model.ptr, config.look)
        self.physics.reset()
        self.physics.place_follower(scenario.follower_start)
        self.physics.place_leader(scenario.leader_start)
        self.physics.set_command_latency(config.camera.latency_s)
        self.driver = (PathDriver(scenario.leader_path) if scenario.leader_path is not None
                       else DRIVERS[config.leader.drive](TruckSpec.from_physics(self.physics), scenario.leader_start))
        clock_seed, noise_seed, fault_seed = np.random.SeedSequence(config.seed).spawn(3)
        self.faults = (FaultInjector(config.run_faults, np.random.default_rng(fault_seed), config.camera.latency_s,
                                     self.physics.numeric("follower/battery_emf_v"))
                       if config.run_faults.active else None)
        lag_s = config.camera.pair_lag_s
        self.clock = (LoggedClock(config.frame_times_s, lag_s) if config.frame_times_s is not None
                      else FrameClock(config.camera.rate_hz, config.camera.jitter_s, np.random.default_rng(clock_seed),
                                      lag_s))
        self.camera = OnboardCamera(self.physics.model.ptr, config.camera, np.random.default_rng(noise_seed))
        self.timestep_s = float(self.physics.model.opt.timestep)
        self.duration_s = config.run_duration_s
        self.step_index = 0
        self.t_prev_s = 0.0
        self._captured_truth: dict = {}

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
        moving = scenario.sheet_speed_mps is not None
        raised = scenario.sheet_raised(self.t_s)
        if raised or moving:  # the sheet goes where the camera and the ball are now
            physics.sync_kinematics()
        if moving:  # sliding across the line of sight (Scenario.sheet_edge_m)
            physics.slide_sheet(scenario, self.t_s)
        else:
            physics.hold_sheet(raised)
        physics.sync_kinematics()

    def next_capture_s(self) -> float:
        """The capture time of the next frame the camera delivers (its delivery time: ``delivered_s``)."""
        if self.faults is None:
            return self.clock.next_s()
        return self.faults.next_capture_s(self.clock.next_s, self.duration_s)

    @property
    def delivered_s(self) -> float:
        """When the frame of the last ``next_capture_s`` reaches the controller: its capture time, or later
        for the second frame of a pair (``CameraConfig.pair_lag_s``)."""
        return self.clock.delivered_s

    def capture(self, t_capture_s: float, t_delivered_s: Optional[float] = None) -> tuple[float, np.ndarray]:
        """Run to ``t_capture_s``, render the frame and take the truth, run on to ``t_delivered_s`` (when later):
        (the delivery time on the physics' clock, the frame)."""
        self._advance_to(round(t_capture_s / self.timestep_s))
        t_s = self.t_s
        image = self.camera.capture(self.physics.data.ptr, t_s - self.t_prev_s)
        self.t_prev_s = t_s
        self._captured_truth = {**self._truth(t_s),  # every frame's truth is its capture's, a paired frame's too
                                **({"capture_t_s": t_s} if self.config.camera.pair_lag_s else {})}
        if t_delivered_s is not None and round(t_delivered_s / self.timestep_s) > self.step_index:
            self._advance_to(round(t_delivered_s / self.timestep_s))
        return self.t_s, image

    def act(self, t_s: float, duty_left: float, duty_right: float) -> dict:
        """The frame's duties to the motors (through the faults, ``CameraConfig.latency_s`` after its delivery
        ``t_s``); the truth at its capture."""
        duties = (duty_left, duty_right)
        if self.faults is not None:
            duties = self.faults.command(self.physics, t_s, *duties)
        self.physics.set_duties(*duties)
        return {**self._captured_truth, **(self.faults.row() if self.faults is not None else {})}

    def _truth(self, t_s: float) -> dict:
        range_m, angle_deg = self.physics.true_range_angle()
        follower, leader = self.physics.follower_pose(), self.physics.leader_pose()
        return {
            "true_range_m": range_m, "true_angle_deg": angle_deg,
            "follower_x_m": follower.x_m, "follower_y_m": follower.y_m, "follower_yaw_deg": follower.yaw_deg,
            "leader_x_m": leader.x_m, "leader_y_m": leader.y_m, "leader_yaw_deg": leader.yaw_deg,
            "sheet_raised": (self.config.scenario.sheet_raised(t_s) if self.config.scenario.sheet_speed_mps is None
                             else self.physics.sheet_raised()),  # a moving sheet: in front of part of the ball
        }

    def close(self) -> None:
        self.camera.close()


def json_ready(summary: dict) -> dict:
    """``summary`` with its non-finite floats as None (JSON has no nan or inf)."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}


class _Columns:
    """The run's telemetry columns, grown in place: 8 bytes a value, not a Python object per frame.

    The controller's columns take the record's types; the others (truth, faults) their first value's.
    """

    def __init__(self, capacity: int = 1024) -> None:
        self.n = 0
        self._arrays = {name: np.empty(capacity, dtype) for name, dtype in COLUMN_DTYPES.items()}

    def add(self, record: TelemetryRecord, extra: Mapping[str, Any]) -> None:
        capacity = len(self._arrays["t_s"])
        if self.n == 0:
            self._arrays.update({name: np.empty(capacity, np.asarray(v).dtype) for name, v in extra.items()})
        elif self.n == capacity:
            self._arrays = {k: np.resize(a, 2 * capacity) for k, a in self._arrays.items()}
        for name in COLUMN_DTYPES:
            self._arrays[name][self.n] = getattr(record, name)
        for name, value in extra.items():
            self._arrays[name][self.n] = value
        self.n += 1

    def columns(self) -> dict[str, np.ndarray]:
        """The columns ``read_telemetry`` gives of the CSV (the same names, order and values; the
        controller's dtypes too), except ``sheet_raised``, which stays bool."""
        return {name: array[:self.n].copy() for name, array in self._arrays.items()}


class _Frames:
    """The onboard frames and masks, streamed to unnamed temporary files: the memory stays flat."""

    def __init__(self, folder: Optional[Path]) -> None:
        self._files: dict[str, IO[bytes]] = {key: tempfile.TemporaryFile(dir=folder) for key in ("camera", "mask")}
        self.n = 0
        self.shape: Optional[tuple[int, int]] = None

    def add(self, image: np.ndarray, mask: Optional[np.ndarray]) -> None:
        self.shape = image.shape[:2]
        self._files["camera"].write(np.ascontiguousarray(image, np.uint8).tobytes())
        self._files["mask"].write((np.zeros(self.shape, bool) if mask is None else np.asarray(mask, bool)).tobytes())
        self.n += 1

    def _layout(self) -> dict[str, tuple[np.dtype, tuple[int, ...]]]:
        return {"camera": (np.dtype(np.uint8), (self.n, *self.shape, 3)),
                "mask": (np.dtype(np.bool_), (self.n, *self.shape))}

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, H, W, 3) uint8 frames and (N, H, W) bool masks, mapped from the files (read-only)."""
        mapped = {}
        for key, (dtype, shape) in self._layout().items():
            self._files[key].flush()
            mapped[key] = np.memmap(self._files[key], dtype=dtype, mode="r", shape=shape)
        return mapped["camera"], mapped["mask"]

    def close(self) -> None:
        for file in self._files.values():
            file.close()


def make_controller(config: RunConfig) -> tuple[Controller, ControllerSpec]:
    """The run's controller (``config.controller``, else the built-in ``Follower``) and where it came from."""
    if config.controller is None:
        return Follower(config.params, keep_mask=config.save_frames), resolve(BUILT_IN)
    spec = resolve(config.controller)
    return build(spec, config.params), spec


class Episode:
    """One run of the closed loop, a frame at a time: what ``twin run`` and ``twin.env`` both step.

    ``next_frame()`` runs the twin to the next capture and renders it (None once the run is over: its
    time is up, or the safety layer stopped the controller); ``respond(t_s, image)`` steps the controller
    behind the safety layer (``controller.safety_layer``), sends its duties and records the row.

    Args:
        config: the run.
        controller: the controller and its source; ``make_controller(config)`` when None.
        telemetry_path: write the telemetry CSV there (the controller's columns, its extra ones, the truth).
        frames_dir: where the frames' temporary files go when ``config.save_frames``.
    """

    def __init__(self, config: RunConfig, controller: Optional[tuple[Controller, ControllerSpec]] = None, *,
                 telemetry_path: Optional[Path] = None, frames_dir: Optional[Path] = None) -> None:
        self.config = config
        self.duration_s = config.run_duration_s
        controller, self.source = controller or make_controller(config)
        self.loop = ClosedLoop(config)
        self.safe = SafeController(controller, config.params, name=self.source.spec,
                                   reserved=config.telemetry_extra_columns, keep_mask=config.save_frames)
        self.columns = _Columns()
        self.frames = _Frames(frames_dir) if config.save_frames else None
        self._telemetry_path = telemetry_path
        self.writer: Optional[TelemetryWriter] = None
        self._t_seen_s: Optional[float] = None
        self.blind_s = 0.0
        """Time since the last frame that showed the ball (since the first frame, before any)."""

    def next_frame(self) -> Optional[tuple[float, np.ndarray]]:
        """The next frame's (delivery time, image), or None when the run is over (the delivery time is the
        capture time, except for the second frame of a pair: ``CameraConfig.pair_lag_s``)."""
        if self.safe.fault is not None:
            return None
        t_capture_s = self.loop.next_capture_s()
        t_delivered_s = self.loop.delivered_s
        return None if t_delivered_s > self.duration_s else self.loop.capture(t_capture_s, t_delivered_s)

    def respond(self, t_s: float, image: np.ndarray) -> tuple[Command, dict]:
        """The controller's step on the frame, its duties sent, the row recorded: (command, truth)."""
        command = self.safe.step(image, t_s)
        truth = self.loop.act(t_s, command.duty_left, command.duty_right)
        row = {**command.columns, **truth}
        if self.writer is None and self._telemetry_path is not None:
            extra = tuple(command.columns) + self.config.telemetry_extra_columns
            self.writer = TelemetryWriter(self._telemetry_path, extra, flush_every_row=False)
        self.columns.add(command.record, row)
        if self.frames is not None:
            self.frames.add(image, command.detection.mask)
        if self.writer is not None:
            self.writer.write(command.record, row)
        if self._t_seen_s is None or command.record.visible:
            self._t_seen_s = t_s
        self.blind_s = t_s - self._t_seen_s
        return command, truth

    def close(self) -> None:
        """The camera's context and the telemetry file closed (the frames stay for ``_Frames.arrays``)."""
        self.loop.close()
        if self.writer is not None:
            self.writer.close()


def _loop(episode: Episode, progress: bool, observer: Optional[FrameObserver] = None) -> _Columns:
    duration_s, bar = episode.duration_s, None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=round(duration_s, 2), desc=episode.config.scenario.name, leave=False,
                   bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]")
    try:
        frame = episode.next_frame()
        while frame is not None:
            command, truth = episode.respond(*frame)
            if observer is not None:
                observer(episode.loop.physics, command, truth, frame[1])
            if bar is not None:
                bar.update(round(episode.loop.t_s - bar.n, 2))
            frame = episode.next_frame()
    finally:
        if bar is not None:
            bar.close()
    if not episode.columns.n:
        raise ValueError(f"duration_s: {duration_s!r} s is shorter than the first frame interval")
    return episode.columns


def _camera_image(camera: CameraConfig) -> dict[str, Any]:
    """The camera's lens and frame size, recorded in summary.json when they are not today's 80x60 pinhole."""
    return {"lens": camera.lens, "width_px": camera.width_px, "height_px": camera.height_px}


_DEFAULT_IMAGE = _camera_image(CameraConfig())


def _summary(config: RunConfig, columns: dict[str, np.ndarray], wall_s: float) -> dict:
    duration_s = config.run_duration_s
    return {
        "scenario": config.scenario.name,
        "follower_start": list(config.scenario.follower_start),
        "kalman": config.params.tracker.enabled,
        "seed": config.seed,
        "duration_s": duration_s,
        "frames": len(columns["t_s"]),
        "camera_hz": config.camera.rate_hz,
        "latency_s": config.camera.latency_s,
        "jitter_s": config.camera.jitter_s,
        **({"pair_lag_s": config.camera.pair_lag_s} if config.camera.pair_lag_s else {}),
        **({"sheet_speed_mps": config.scenario.sheet_speed_mps,
            "sheet_raised_s": [list(span) for span in config.scenario.sheet_raised_s]}
           if config.scenario.sheet_speed_mps is not None else {}),
        "preset": config.preset_name,
        "params_file": None if config.params_path is None else str(Path(config.params_path).resolve()),
        "twin_physics": "params file" if config.chassis is not None else "model",
        "ball": config.params.perception.color,
        **({"leader": asdict(config.leader)} if config.leader.active else {}),
        **({"camera_image": _camera_image(config.camera)} if _camera_image(config.camera) != _DEFAULT_IMAGE else {}),
        **({"physics": config.physics} if config.physics != "default" else {}),
        "desired_range_m": config.params.steering.desired_range_m,
        **summarize(columns, config.params.steering.desired_range_m),
        "wall_s": wall_s,
        "realtime_factor": duration_s / wall_s,
    }


def run_params_text(config: RunConfig) -> str:
    """The run's effective params file: every controller table, and ``[twin]`` when the run set one."""
    source = f"preset {config.preset_name or 'unknown'}" + (f" + {config.params_path}" if config.params_path else "")
    header = f"Written by `twin run {config.scenario.name}`: the params it ran with ({source})."
    return params_text(config.params, config.chassis, header)


def _simulate(config: RunConfig, folder: Optional[RunFolder], progress: bool,
              observer: Optional[FrameObserver] = None) -> RunResult:
    """The closed loop; with ``folder``, telemetry, summary, params and frames under their temporary names."""
    config.run_duration_s  # noqa: B018  (refuses a bad duration before the world is built)
    out_dir = None if folder is None else folder.path
    episode = Episode(config, telemetry_path=None if out_dir is None else folder.part(out_dir / "telemetry.csv"),
                      frames_dir=out_dir)
    frames = episode.frames
    try:
        start = time.perf_counter()
        try:
            if observer is not None:
                observer.start(episode.loop.physics)
                start = time.perf_counter()  # the loop's time starts after the observer's start
            recorded = _loop(episode, progress, observer)
        finally:
            wall_s = time.perf_counter() - start
            episode.close()
        columns = recorded.columns()
        summary = {**_summary(config, columns, wall_s), **episode.source.summary(), "safe_stop": episode.safe.fault}
        camera, masks = frames.arrays() if frames is not None else (None, None)
        if out_dir is not None:
            folder.part(out_dir / "summary.json").write_text(json.dumps(json_ready(summary), indent=2) + "\n")
            folder.part(out_dir / "params.toml").write_text(run_params_text(config), encoding="utf-8")
            if camera is not None:
                write_frames(folder.part(out_dir / NPZ_NAME), camera, columns["frame"], masks, compressed=True)
    finally:
        if frames is not None:
            frames.close()  # the mapped arrays stay readable; the file goes when they do
    return RunResult(summary, columns, camera, masks)


def run(config: RunConfig, out_dir: Optional[Path] = None, *, progress: bool = False,
        extras: Optional[Callable[[RunResult, RunFolder], None]] = None,
        observer: Optional[FrameObserver] = None) -> RunResult:
    """Run the closed loop; with ``out_dir`` write telemetry.csv, summary.json, params.toml (and frames.npz).

    The folder is locked for the whole run (a second writer gets ``ValueError``), the previous
    run's outputs (``RUN_OUTPUTS``) are cleared, and every file appears at the end, together;
    ``extras(result, folder)`` adds its own files (``twin.viz.run_outputs``: the figure, the video) before.
    ``wall_s`` and ``realtime_factor`` time the loop itself, after the world is built (with ``observer``'s
    calls once per frame, not its ``start``: see ``FrameObserver``).
    """
    if out_dir is None:
        return _simulate(config, None, progress, observer)
    with RunFolder(out_dir, clears=RUN_OUTPUTS) as folder:
        result = _simulate(config, folder, progress, observer)
        if extras is not None:
            extras(result, folder)
        folder.commit()
    return result
