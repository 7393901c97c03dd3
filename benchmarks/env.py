"""The environment's benchmark: env steps per second, the fast physics, 2 workers against 1, start-up.

    python -m benchmarks.env

Each ratio is measured in the same run. The fast physics is ``WorldOptions.physics = "fast"``
(``twin.sim.world.PHYSICS``: a 4 ms Newton step instead of ``room.xml``'s 2 ms CG); its rows say how far it
moves the open-loop Section III numbers (``calibration.fit.section3_runs``: the straight runs, the spins,
Eq. 5's s_d and Eq. 21's theta_0), and where an env step's time goes with it. The vector env's rows
count the workers' CPU seconds too (``/proc``) and how many cores the machine gives (2 busy loops against
1, before and after): on a shared machine the wall-clock ratio measures the load.
"""
from __future__ import annotations

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads

import functools  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

import twin.env  # noqa: E402,F401  (registers FollowerTwin-v0)
from benchmarks.table import publish, table_head, table_row  # noqa: E402
from benchmarks.twin import _timed  # noqa: E402
from calibration.fit import section3_runs  # noqa: E402
from calibration.fit.measurements import load_measurements  # noqa: E402
from controller.follower import Follower  # noqa: E402
from controller.params import preset  # noqa: E402
from twin.env import FollowerTwinEnvironment  # noqa: E402
from twin.run import RunConfig  # noqa: E402
from twin.scenario.catalog import get_scenario  # noqa: E402
from twin.sim.chassis_params import model_chassis  # noqa: E402
from twin.sim.world import PHYSICS  # noqa: E402

CIRCLING = np.array([0.4, 1.0])
"""Open-loop duties that circle clear of the walls (as in ``benchmarks.twin``)."""
FAST_HZ = 15.0
VECTOR_STEPS = 300
REPEATS = 3


def _config(rate_hz: float = 10.0, physics: str = "default") -> RunConfig:
    config = RunConfig(get_scenario("circle"), preset("paper"), duration_s=30.0, physics=physics)
    return replace(config, camera=replace(config.camera, rate_hz=rate_hz))


def env_steps_per_s(config: RunConfig, follower: bool = False) -> tuple[float, float]:
    """(steps per wall second, per CPU second of this process) of one episode: circling duties, or the Follower."""
    env = FollowerTwinEnvironment(config)
    step = env.reset()
    driver = Follower(config.params) if follower else None
    steps, start, cpu_start = 0, time.perf_counter(), time.process_time()
    while not step.last():
        action = CIRCLING if driver is None else driver.step(step.observation["frame"], float(step.observation["t_s"]))
        step = env.step(action)
        steps += 1
    wall_s, cpu_s = time.perf_counter() - start, time.process_time() - cpu_start
    env.close()
    return steps / wall_s, steps / cpu_s


def step_parts_ms(config: RunConfig) -> dict[str, float]:
    """Milliseconds per env step of one episode, split: physics, the truck's driver, the render (scene,
    ``mjr_render`` and ``readPixels``), the exposure, the safety layer and the action, the rest."""
    env = FollowerTwinEnvironment(config)
    step = env.reset()
    loop, episode = env.episode.loop, env.episode
    renderer = loop.camera._renderer  # pooled: its timers are taken off again below
    parts = dict.fromkeys(("physics (advance, supply)", "truck driver", "render: update_scene",
                           "render: mjr_render + readPixels", "camera: exposure, noise", "safety layer + action"), 0.0)
    owners = ((loop.physics, "advance"), (loop.driver, "step"), (renderer, "update_scene"), (renderer, "render"),
              (loop.camera, "capture"), (episode.safe, "step"))
    for (owner, name), part in zip(owners, parts):
        setattr(owner, name, _timed(parts, part, getattr(owner, name)))
    steps, start = 0, time.perf_counter()
    try:
        while not step.last():
            step = env.step(CIRCLING)
            steps += 1
        wall_s = time.perf_counter() - start
    finally:
        for owner, name in owners:
            delattr(owner, name)
        env.close()
    parts["camera: exposure, noise"] -= parts["render: update_scene"] + parts["render: mjr_render + readPixels"]
    parts["the rest: kinematics, truth, telemetry, env"] = wall_s - sum(parts.values())
    return {name: 1e3 * seconds / steps for name, seconds in parts.items()} | {"total": 1e3 * wall_s / steps}


def section_iii(physics: str) -> dict[str, float]:
    """Section III's open-loop numbers on the model's twin with ``physics``: the straight runs' speeds,
    the spins' yaw rates, Eq. 5's s_d, Eq. 21's theta_0, and the circling duties' speed and yaw rate."""
    measurements = load_measurements()
    floor = section3_runs.TwinFloor(model_chassis(), world_physics=physics)
    numbers = {f"speed at duty {s.duty:g}, m/s": floor.drive(s.duty, s.duty).speed_mps for s in measurements.straight}
    numbers |= {f"spin {s.duty_left:g} / {s.duty_right:g}, deg/s": floor.drive(s.duty_left, s.duty_right).yaw_rate_dps
                for s in measurements.spin}
    full_mps = numbers.get("speed at duty 1, m/s") or floor.drive(1.0, 1.0).speed_mps  # run once
    numbers["Eq. 5 s_d"] = section3_runs.fit_speed_decay(full_mps, section3_runs.decay_rows(floor))
    c = measurements.straight_correction
    bracket_deg = (c.theta0_deg - c.sigma_deg, c.theta0_deg + c.sigma_deg)
    numbers["Eq. 21 theta_0, deg"] = section3_runs.straight_theta0_deg(floor, preset("paper").steering, bracket_deg)
    circling = floor.drive(*CIRCLING)
    numbers["(not III) 0.4 / 1 speed, m/s"] = circling.speed_mps
    numbers["(not III) 0.4 / 1 yaw rate, deg/s"] = circling.yaw_rate_dps
    return numbers


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (``/proc/PID/stat``)."""
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def vector_steps_per_s(workers: int) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second of a worker) of ``workers`` circle envs in
    ``AsyncVectorEnv`` (spawned, one process, one EGL context each), all together."""
    make = functools.partial(gymnasium.make, "twin.env:FollowerTwin-v0", scenario="circle", duration_s=30.0,
                             lost_after_s=None)
    envs = gymnasium.vector.AsyncVectorEnv([make] * workers, context="spawn")
    try:
        envs.reset(seed=list(range(workers)))
        actions = np.tile(CIRCLING, (workers, 1))
        envs.step(actions)  # every worker has built its world and its renderer
        pids = [process.pid for process in envs.processes]
        cpu_start, start = sum(map(_cpu_s, pids)), time.perf_counter()
        for _ in range(VECTOR_STEPS):
            envs.step(actions)
        wall_s, cpu_s = time.perf_counter() - start, sum(map(_cpu_s, pids)) - cpu_start
        return workers * VECTOR_STEPS / wall_s, workers * VECTOR_STEPS / cpu_s
    finally:
        envs.close()


SPIN = "import time\nn, end = 0, time.perf_counter() + 1.0\nwhile time.perf_counter() < end: n += 1\nprint(n)"
"""A busy loop of 1 s in Python that prints how many turns it made."""


def parallel_capacity() -> float:
    """Turns of 2 busy loops run together over those of 1 alone: how many cores the machine gives now (2 when free)."""
    def turns(processes: int) -> int:
        children = [subprocess.Popen([sys.executable, "-c", SPIN], stdout=subprocess.PIPE, text=True)
                    for _ in range(processes)]
        return sum(int(child.communicate()[0]) for child in children)

    return turns(2) / turns(1)


FIRST_FRAME = """
import time; t0 = time.perf_counter()
from twin.sim.gl import choose_backend; choose_backend()
import filterpy.kalman; t1 = time.perf_counter()
from twin.run import Episode, RunConfig; from twin.scenario.catalog import get_scenario; t2 = time.perf_counter()
episode = Episode(RunConfig(get_scenario("left-turn"), duration_s=0.2)); t3 = time.perf_counter()
episode.next_frame(); t4 = time.perf_counter(); episode.close(); import json
print(json.dumps({"filterpy": t1 - t0, "imports": t2 - t1, "world, renderer": t3 - t2, "first frame": t4 - t3,
                  "python": t4 - t0}))
"""
"""``twin run left-turn`` to its first frame in a fresh process, in stages (seconds after the interpreter started)."""


def first_frame_s() -> list[tuple[float, dict[str, float]]]:
    """(whole process, its stages) of ``REPEATS`` fresh processes to the first frame, in their order."""
    runs = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", FIRST_FRAME], check=True, capture_output=True, text=True)
        runs.append((time.perf_counter() - start, json.loads(out.stdout.strip().splitlines()[-1])))
    return runs


def _change(new: float, old: float) -> str:
    """Relative change, or the absolute one of a number near zero (a car standing still, Eq. 5's s_d of the twin)."""
    return f"{(new / old - 1) * 100:+.2f} %" if abs(old) >= 0.1 else f"{new - old:+.4f}"


def main() -> None:
    """Print the benchmark table."""
    config, slow15, fast15 = _config(), _config(FAST_HZ), _config(FAST_HZ, "fast")
    default_sps, default_cpu = np.max([env_steps_per_s(config) for _ in range(2)], axis=0)
    follower_sps, follower_cpu = np.max([env_steps_per_s(config, follower=True) for _ in range(2)], axis=0)
    base, fast_ = np.zeros(2), np.zeros(2)
    for _ in range(2 * REPEATS - 1):  # alternating, so a busy moment hits both
        base = np.maximum(base, env_steps_per_s(slow15))
        fast_ = np.maximum(fast_, env_steps_per_s(fast15))
    (base_sps, base_cpu), (fast_sps, fast_cpu) = base, fast_
    parts = min((step_parts_ms(fast15) for _ in range(REPEATS)), key=lambda p: p["total"])
    slow, fast = section_iii("default"), section_iii("fast")
    capacity, one, two = parallel_capacity(), np.zeros(2), np.zeros(2)
    for _ in range(2):  # alternating, best of 2
        one, two = np.maximum(one, vector_steps_per_s(1)), np.maximum(two, vector_steps_per_s(2))
    (one, one_cpu), (two, two_cpu) = one, two
    capacity = min(capacity, parallel_capacity())
    starts = first_frame_s()
    process_s, stages = min(starts, key=lambda result: result[0])
    rate = config.camera.rate_hz
    render_ms = parts["render: update_scene"] + parts["render: mjr_render + readPixels"]
    physics_ms = parts["physics (advance, supply)"]
    lines = [
        *table_head("environment (twin.env, FollowerTwin-v0; one core unless said)", "same run"),
        table_row(f"env steps/s, 30 s circle, {rate:g} Hz, default physics", f"{default_sps:.0f}/s",
                  f"{default_sps / rate:.0f}x real time; {default_cpu:.0f}/CPU-s", ""),
        table_row("  the built-in Follower driving the env", f"{follower_sps:.0f}/s",
                  f"{follower_sps / rate:.0f}x real time; {follower_cpu:.0f}/CPU-s", ""),
        table_row(f"env steps/s at {FAST_HZ:g} Hz, default physics (2 ms, CG)", f"{base_sps:.0f}/s",
                  f"{base_sps / FAST_HZ:.0f}x real time; {base_cpu:.0f}/CPU-s", ""),
        table_row(f"env steps/s at {FAST_HZ:g} Hz, physics=fast ({1e3 * PHYSICS['fast']['timestep']:g} ms, "
                  f"{PHYSICS['fast']['solver']})", f"{fast_sps:.0f}/s",
                  f"{fast_sps / base_sps:.2f} x default; {fast_cpu:.0f}/CPU-s = {fast_cpu / base_cpu:.2f} x",
                  "1,500/s (100x at 15 Hz)"),
        *(table_row(f"    {name}", f"{ms:.3f} ms", f"{100 * ms / parts['total']:.0f} % of a step", "")
          for name, ms in parts.items() if name != "total"),
        table_row("    the render alone: the fastest step it allows", f"{1e3 / render_ms:.0f}/s",
                  f"{render_ms:.3f} ms a frame", ""),
        table_row("    everything but the physics: the ceiling", f"{1e3 / (parts['total'] - physics_ms):.0f}/s",
                  f"{parts['total'] - physics_ms:.3f} ms a step", "1,500/s: 0.667 ms"),
        *(table_row(f"  Section III fast vs default: {name}", _change(fast[name], slow[name]),
                    f"{slow[name]:.4g} default, {fast[name]:.4g} fast",
                    "within 1 %" if "not III" not in name and abs(slow[name]) >= 0.1 else "")
          for name in slow),
        table_row("AsyncVectorEnv, 2 workers / 1 (wall clock)", f"{two / one:.2f}x",
                  f"{two:.0f}/s against {one:.0f}/s", "1.8x"),
        table_row("  steps per CPU second of a worker, 2 / 1", f"{two_cpu / one_cpu:.2f}x",
                  f"{two_cpu:.0f} against {one_cpu:.0f}/CPU-s; load {os.getloadavg()[0]:.1f}", "1.0x: no contention"),
        table_row("  on 2 free cores (2 x the CPU ratio)", f"{2 * two_cpu / one_cpu:.2f}x", "", "1.8x"),
        table_row("  the machine now: 2 busy loops / 1", f"{capacity:.2f}x", "the wall-clock ratio's ceiling",
                  "2.0x: both cores free"),
        table_row(f"start-up to the first frame (process, left-turn; best of {REPEATS})", f"{process_s:.2f} s",
                  f"{stages['python']:.2f} s of it in Python; first {starts[0][0]:.2f} s", "1.2 s"),
        *(table_row(f"  {name}", f"{seconds:.2f} s", "", "") for name, seconds in stages.items() if name != "python"),
    ]
    publish("env", "\n".join(lines))


if __name__ == "__main__":
    main()
