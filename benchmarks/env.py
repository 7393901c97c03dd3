"""The environment's benchmark: env steps per second, a faster physics step, 2 workers against 1, start-up.

    python -m benchmarks.env

Each ratio is measured in the same run. The fast physics is a 4 ms step instead of the model's 2 ms
(``models/arena/room.xml``), set on a private copy of the model for this bench only; its rows say how far
it moves the open-loop Section III numbers (``twin.sim.fixed_duty_motion``).
"""
from __future__ import annotations

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads

import contextlib  # noqa: E402
import functools  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from typing import Iterator  # noqa: E402

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import twin.env  # noqa: E402,F401  (registers FollowerTwin-v0)
from benchmarks.table import publish, table_head, table_row  # noqa: E402
from controller.follower import Follower  # noqa: E402
from controller.params import preset  # noqa: E402
from twin.env import FollowerTwinEnvironment  # noqa: E402
from twin.run import RunConfig  # noqa: E402
from twin.scenario.catalog import get_scenario  # noqa: E402
from twin.sim.fixed_duty_motion import measure_motion  # noqa: E402
from twin.sim.physics import TwinPhysics  # noqa: E402

CIRCLING = np.array([0.4, 1.0])
"""Open-loop duties that circle clear of the walls (as in ``benchmarks.twin``)."""
SECTION_III_DUTIES = ((1.0, 1.0), (0.6, 0.6), (0.4, 1.0), (1.0, 0.0))
"""Straight at full and part duty, a curve, a spin on the spot: the stopwatch runs of Section III."""
FAST_STEP_S = 0.004
VECTOR_STEPS = 150


def _config(duration_s: float = 30.0) -> RunConfig:
    return RunConfig(get_scenario("circle"), preset("paper"), duration_s=duration_s)


@contextlib.contextmanager
def physics_step(timestep_s: float) -> Iterator[None]:
    """Inside, every world the twin builds steps ``timestep_s`` (on its own copy of the model)."""
    original = TwinPhysics.from_world.__func__

    def with_step(cls, *args, own_model: bool = False):
        physics = original(cls, *args, own_model=True)
        physics.model.opt.timestep = timestep_s
        return physics

    TwinPhysics.from_world = classmethod(with_step)
    try:
        yield
    finally:
        TwinPhysics.from_world = classmethod(original)


def env_steps_per_s(config: RunConfig, follower: bool = False) -> tuple[float, float]:
    """(steps per second, times real time) of one episode on one core: circling duties, or the Follower."""
    env = FollowerTwinEnvironment(config)
    step = env.reset()
    driver = Follower(config.params) if follower else None
    steps, start = 0, time.perf_counter()
    while not step.last():
        action = CIRCLING if driver is None else driver.step(step.observation["frame"], float(step.observation["t_s"]))
        step = env.step(action)
        steps += 1
    wall_s = time.perf_counter() - start
    env.close()
    return steps / wall_s, config.run_duration_s / wall_s


def section_iii(timestep_s: float) -> list[tuple[float, float]]:
    """(speed m/s, yaw rate deg/s) of each of ``SECTION_III_DUTIES``, open loop."""
    physics = TwinPhysics.from_world(own_model=True)
    physics.model.opt.timestep = timestep_s
    return [(m.speed_mps, m.yaw_rate_dps) for m in (measure_motion(physics, *d) for d in SECTION_III_DUTIES)]


def vector_steps_per_s(workers: int) -> float:
    """Steps per second of ``workers`` circle envs in ``AsyncVectorEnv`` (one process each), all together."""
    make = functools.partial(gymnasium.make, "twin.env:FollowerTwin-v0", scenario="circle", duration_s=30.0,
                             lost_after_s=None)
    envs = gymnasium.vector.AsyncVectorEnv([make] * workers, context="spawn")
    try:
        envs.reset(seed=list(range(workers)))
        actions = np.tile(CIRCLING, (workers, 1))
        envs.step(actions)  # every worker has built its world and its renderer
        start = time.perf_counter()
        for _ in range(VECTOR_STEPS):
            envs.step(actions)
        return workers * VECTOR_STEPS / (time.perf_counter() - start)
    finally:
        envs.close()


FIRST_FRAME = ("import time; t0 = time.perf_counter(); from twin.sim.gl import choose_backend; choose_backend(); "
               "from twin.run import RunConfig, run; from twin.scenario.catalog import get_scenario; "
               "run(RunConfig(get_scenario('circle'), duration_s=0.2)); print(time.perf_counter() - t0)")


def first_frame_s() -> tuple[float, float]:
    """(whole process, in Python after the interpreter) of a run of one frame: imports, GL, world, frame."""
    best = (float("inf"), float("inf"))
    for _ in range(3):
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", FIRST_FRAME], check=True, capture_output=True, text=True)
        best = min(best, (time.perf_counter() - start, float(out.stdout.split()[-1])))
    return best


def main() -> None:
    """Print the benchmark table."""
    config = _config()
    default_sps, default_x = max(env_steps_per_s(config) for _ in range(2))
    follower_sps, follower_x = max(env_steps_per_s(config, follower=True) for _ in range(2))
    fast_config = replace(config, camera=replace(config.camera, rate_hz=15.0))
    with physics_step(FAST_STEP_S):
        fast_sps, fast_x = max(env_steps_per_s(fast_config) for _ in range(2))
    base_sps, base_x = max(env_steps_per_s(fast_config) for _ in range(2))
    slow, fast = section_iii(0.002), section_iii(FAST_STEP_S)
    one, two = vector_steps_per_s(1), vector_steps_per_s(2)
    process_s, python_s = first_frame_s()
    rate = config.camera.rate_hz
    lines = [
        *table_head("environment (twin.env, FollowerTwin-v0; one core unless said)", "same run"),
        table_row(f"env steps/s, 30 s circle, {rate:g} Hz, 2 ms physics", f"{default_sps:.0f}/s",
                  f"{default_x:.0f}x real time", ""),
        table_row("  the built-in Follower driving the env", f"{follower_sps:.0f}/s", f"{follower_x:.0f}x real time",
                  ""),
        table_row("env steps/s at 15 Hz, 2 ms physics", f"{base_sps:.0f}/s", f"{base_x:.0f}x real time", ""),
        table_row(f"env steps/s at 15 Hz, {1e3 * FAST_STEP_S:g} ms physics", f"{fast_sps:.0f}/s",
                  f"{fast_x:.0f}x real time = {fast_sps / base_sps:.2f} x 2 ms", "1,500/s (100x at 15 Hz)"),
        *(table_row(f"  Section III at {d[0]:g}/{d[1]:g}: speed, yaw rate", f"{(f[0] / s[0] - 1) * 100:+.2f} %",
                    f"{s[0]:.3f} m/s, {s[1]:.1f} deg/s at 2 ms; yaw {(f[1] - s[1]):+.2f} deg/s", "within 1 %")
          for d, s, f in zip(SECTION_III_DUTIES, slow, fast, strict=True)),
        table_row("AsyncVectorEnv, 2 workers / 1 (spawned, own EGL each)", f"{two / one:.2f}x",
                  f"{two:.0f}/s against {one:.0f}/s", "1.8x"),
        table_row("start-up to the first frame (process, run of one frame)", f"{process_s:.2f} s",
                  f"{python_s:.2f} s after the interpreter", "1.2 s"),
    ]
    publish("env", "\n".join(lines))


if __name__ == "__main__":
    main()
