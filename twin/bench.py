"""The twin's benchmark: real-time factors, render cost, and the open-loop motion against Section III.

    python -m twin.bench

Everything runs in this process on one core (Mesa draws in the calling thread).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from controller.follower import Follower
from controller.params import preset
from twin.camera import CameraConfig, OnboardCamera
from twin.run import RunConfig, run
from twin.scenarios import get_scenario
from twin.sim import Pose2D, TwinPhysics, measure_motion

CIRCLE_HZ = 15.0
REPEATS = 3
MOTION_TARGETS = (  # (label, duty_left, duty_right, what, target, tolerance) from Section III
    ("speed at duty 1.0", 1.0, 1.0, "speed_mps", 0.52, 0.10),
    ("speed at duty 0.6", 0.6, 0.6, "speed_mps", 0.31, 0.10),
    ("speed at duty 0.55 (dead band)", 0.55, 0.55, "speed_mps", 0.0, None),
    ("spin, right 1.0 / left 0 (CCW)", 0.0, 1.0, "yaw_rate_dps", 130.0, 0.15),
    ("spin, left 1.0 / right 0 (CW)", 1.0, 0.0, "yaw_rate_dps", -134.0, 0.15),
)


def physics_only_factor(seconds: float = 30.0) -> float:
    """Real-time factor of the physics alone: the follower circling on open-loop duties.

    The circle (0.65 m radius at duties 0.6 / 1.0) stays clear of the room: a car pressed
    against a wall costs the solver more and would measure the wall.
    """
    physics = TwinPhysics.from_world()
    best = 0.0
    for _ in range(REPEATS):
        physics.reset()
        physics.place_follower(Pose2D(0.0, -1.0, 0.0))
        physics.set_duties(0.6, 1.0)
        start = time.perf_counter()
        physics.advance(round(seconds / physics.model.opt.timestep))
        best = max(best, seconds / (time.perf_counter() - start))
        if physics.follower_bumped():
            raise RuntimeError("the benchmark's circle ran into the room: choose other duties")
    return best


def frame_costs_ms(frames: int = 300) -> tuple[float, float]:
    """Median milliseconds per 80x60 frame: rendered and exposed; the controller's step on it."""
    physics = TwinPhysics.from_world()
    physics.place_follower(Pose2D(-0.59, -1.1, 0.0))
    physics.place_leader(Pose2D(0.3, -1.1, 0.0))
    physics.sync_kinematics()
    camera = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    follower = Follower(preset("paper"))
    render, control = [], []
    try:
        for i in range(frames):
            start = time.perf_counter()
            frame = camera.capture(physics.data.ptr, 0.1)
            middle = time.perf_counter()
            follower.step(frame, 0.1 * i)
            render.append(middle - start)
            control.append(time.perf_counter() - middle)
    finally:
        camera.close()
    return 1e3 * statistics.median(render), 1e3 * statistics.median(control)


def closed_loop_factor() -> tuple[float, int]:
    """Best real-time factor of the 30 s circle at 80x60 and CIRCLE_HZ, filter on, and its frame count."""
    config = RunConfig(get_scenario("circle"), preset("paper"), CameraConfig(rate_hz=CIRCLE_HZ))
    summaries = [run(config).summary for _ in range(REPEATS)]
    return max(s["realtime_factor"] for s in summaries), summaries[0]["frames"]


def _row(label: str, value: str, target: str) -> str:
    return f"| {label:<50} | {value:>14} | {target:<22} |"


def main() -> None:
    """Print the benchmark table."""
    loop, frames = closed_loop_factor()
    render_ms, control_ms = frame_costs_ms()
    lines = [_row("twin", "value", "target"), _row("-" * 50, "-" * 14, "-" * 22),
             _row(f"30 s circle, 80x60, {CIRCLE_HZ:g} Hz, closed loop, {frames} frames", f"{loop:.0f}x", "100x real time"),
             _row("physics only (2 ms steps)", f"{physics_only_factor():.0f}x", "115-300x"),
             _row("render + exposure, 80x60", f"{render_ms:.2f} ms", "about 0.5-1.3 ms"),
             _row("controller step (paper preset)", f"{control_ms:.2f} ms", "")]
    physics = TwinPhysics.from_world()
    for label, left, right, what, target, tolerance in MOTION_TARGETS:
        value = getattr(measure_motion(physics, left, right), what)
        unit = "m/s" if what == "speed_mps" else "deg/s"
        goal = f"{target:g} {unit}" + (f" +-{100 * tolerance:.0f} %" if tolerance else " (no motion)")
        lines.append(_row(label, f"{value:.3f} {unit}", goal))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
