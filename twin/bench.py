"""The twin's benchmark: one table of where the time goes, each part against its previous way or floor.

    python -m twin.bench

Everything runs on one core (Mesa draws in the calling thread). "Previous" is the stepping
before supply blocks (the supply solved before every 2 ms step, ``set_supply_block_steps(1)``)
and the GL probe child, both kept, measured in the same run; the floor of the closed loop is
``mj_step`` alone plus the camera and the controller as timed inside the loop.
"""
from __future__ import annotations

from twin.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads

import json  # noqa: E402
import os  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Callable  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from controller.follower import Follower  # noqa: E402
from controller.params import preset  # noqa: E402
from twin import gl  # noqa: E402
from twin.camera import CameraConfig, OnboardCamera, give_back_renderer, take_renderer  # noqa: E402
from twin.run import ClosedLoop, RunConfig, run  # noqa: E402
from twin.scenarios import get_scenario  # noqa: E402
from twin.open_loop import measure_motion  # noqa: E402
from twin.physics import SUPPLY_BLOCK_STEPS, Pose2D, TwinPhysics  # noqa: E402
from twin.world import WorldOptions, build_world  # noqa: E402

CIRCLE_HZ = 15.0
REPEATS = 3
PHYSICS_S = 10.0
MOTION_TARGETS = (  # (label, duty_left, duty_right, what, target, tolerance) from Section III
    ("speed at duty 1.0", 1.0, 1.0, "speed_mps", 0.52, 0.10),
    ("speed at duty 0.6", 0.6, 0.6, "speed_mps", 0.31, 0.10),
    ("speed at duty 0.55 (dead band)", 0.55, 0.55, "speed_mps", 0.0, None),
    ("spin, right 1.0 / left 0 (CCW)", 0.0, 1.0, "yaw_rate_dps", 130.0, 0.15),
    ("spin, left 1.0 / right 0 (CW)", 1.0, 0.0, "yaw_rate_dps", -134.0, 0.15),
)
SOLVERS = {mujoco.mjtSolver.mjSOL_NEWTON: "Newton", mujoco.mjtSolver.mjSOL_CG: "CG", mujoco.mjtSolver.mjSOL_PGS: "PGS"}
"""The solvers timed per step on the same circle (``models/arena/room.xml`` picks one)."""


def _best_s(action: Callable[[], object], repeats: int = REPEATS) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        best = min(best, time.perf_counter() - start)
    return best


def _circling(physics: TwinPhysics) -> TwinPhysics:
    """The follower on open-loop duties 0.6 / 1.0: a 0.65 m circle clear of the room (a car pressed
    against a wall costs the solver more and would measure the wall)."""
    physics.reset()
    physics.place_follower(Pose2D(0.0, -1.0, 0.0))
    physics.set_duties(0.6, 1.0)
    physics.advance(1)
    return physics


def physics_costs_us() -> dict[str, float]:
    """Microseconds per 2 ms step: ``advance`` with supply blocks and the previous way, ``mj_step``
    alone (the volts held), one supply solve, and ``mj_step`` with other solvers."""
    physics = _circling(TwinPhysics.from_world())
    steps = round(PHYSICS_S / physics.model.opt.timestep)
    m, d = physics.model.ptr, physics.data.ptr
    costs = {"advance": _best_s(lambda: physics.advance(steps)) / steps * 1e6}
    physics.set_supply_block_steps(1)
    costs["advance, previous"] = _best_s(lambda: physics.advance(steps)) / steps * 1e6
    if physics.follower_bumped():
        raise RuntimeError("the benchmark's circle ran into the room: choose other duties")
    costs["mj_step"] = _best_s(lambda: mujoco.mj_step(m, d, steps)) / steps * 1e6
    solves = 2000
    costs["supply"] = _best_s(lambda: [physics._apply_supply() for _ in range(solves)]) / solves * 1e6
    for solver, name in SOLVERS.items():
        if solver != m.opt.solver:
            other = _circling(TwinPhysics.from_mjcf_model(build_world()))
            other.model.ptr.opt.solver = solver
            costs[f"mj_step {name}"] = _best_s(lambda: mujoco.mj_step(other.model.ptr, other.data.ptr, steps)) / steps * 1e6
    return costs


def model_solver() -> str:
    """The name of the solver the model uses."""
    return SOLVERS[mujoco.mjtSolver(TwinPhysics.from_world().model.ptr.opt.solver)]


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


def circle_config() -> RunConfig:
    """The 30 s circle at 80x60 and CIRCLE_HZ, filter on."""
    return RunConfig(get_scenario("circle"), preset("paper"), CameraConfig(rate_hz=CIRCLE_HZ))


def _timed(parts: dict[str, float], part: str, method: Callable) -> Callable:
    """``method``, adding its wall time to ``parts[part]``."""
    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            parts[part] += time.perf_counter() - start
    return timed


def frame_loop_s(config: RunConfig, block_steps: int) -> tuple[float, int, dict[str, float]]:
    """Wall seconds and frames of ``ClosedLoop.frame`` over the run, the supply solved every
    ``block_steps``, and the seconds spent in the physics, the camera and the controller."""
    loop = ClosedLoop(config)
    loop.physics.set_supply_block_steps(block_steps)
    parts = dict.fromkeys(("physics (advance)", "camera (render, exposure)", "controller (Follower.step)"), 0.0)
    for (owner, name), part in zip(((loop.physics, "advance"), (loop.camera, "capture"), (loop.follower, "step")), parts):
        setattr(owner, name, _timed(parts, part, getattr(owner, name)))
    frames = 0
    try:
        start = time.perf_counter()
        t_capture_s = loop.clock.next_s()
        while t_capture_s <= config.run_duration_s:
            loop.frame(t_capture_s)
            t_capture_s = loop.clock.next_s()
            frames += 1
        return time.perf_counter() - start, frames, parts
    finally:
        loop.close()


def start_up_costs_s() -> dict[str, float]:
    """In-process start-up: the GL choice (in-process EGL check, and the previous probe child), the
    first world compile and a cached one, a new renderer and a pooled one."""
    costs = {"egl check": _best_s(gl.egl_works), "egl probe child": _best_s(lambda: gl._probe("egl"), 1)}
    options = get_scenario("circle").world or WorldOptions()
    costs["compile world"] = _best_s(lambda: TwinPhysics.from_mjcf_model(build_world(options)))
    costs["cached world"] = _best_s(lambda: TwinPhysics.from_world(options))
    physics = TwinPhysics.from_world(options)
    model = physics.model.ptr
    costs["new renderer"] = _best_s(lambda: mujoco.Renderer(model, 60, 80).close())
    costs["pooled renderer"] = _best_s(lambda: give_back_renderer(model, take_renderer(model, 60, 80)))
    return costs


def _process_s(args: list[str], env: dict[str, str]) -> float:
    return _best_s(lambda: subprocess.run(args, env=env, check=True, capture_output=True))


def process_costs_s() -> dict[str, float]:
    """Whole processes: ``import twin``, ``import twin.run`` and the two imports that dominate it
    (``filterpy.kalman`` pulls in ``scipy.stats``), ``twin --help``, ``twin run circle --quiet`` (its
    own ``wall_s`` is the loop: the rest is start-up)."""
    env = dict(os.environ)
    twin_cli = [str(Path(sys.executable).with_name("twin"))]
    costs = {
        "python": _process_s([sys.executable, "-c", "pass"], env),
        "import twin": _process_s([sys.executable, "-c", "import twin"], env),
        "import mujoco": _process_s([sys.executable, "-c", "import mujoco"], env),
        "import filterpy": _process_s([sys.executable, "-c", "import filterpy.kalman"], env),
        "import twin.run": _process_s([sys.executable, "-c", "import twin.run"], env),
        "twin --help": _process_s(twin_cli + ["--help"], env),
    }
    with tempfile.TemporaryDirectory() as out:
        costs["twin run circle"] = _process_s(twin_cli + ["run", "circle", "--quiet", "--out", out], env)
        summary = json.loads((Path(out) / "summary.json").read_text())
    costs["twin run circle, loop"] = summary["wall_s"]
    costs["twin run circle, simulated"] = summary["duration_s"]
    return costs


def motion_rows() -> list[tuple[str, str, float, float]]:
    """Section III's open-loop numbers: (label, Section III, with supply blocks, the previous stepping)."""
    physics = TwinPhysics.from_world()
    rows = []
    for label, left, right, what, target, tolerance in MOTION_TARGETS:
        unit = "m/s" if what == "speed_mps" else "deg/s"
        goal = f"{target:g} {unit}" + (f" +-{100 * tolerance:.0f} %" if tolerance else " (no motion)")
        physics.set_supply_block_steps(SUPPLY_BLOCK_STEPS)
        new = getattr(measure_motion(physics, left, right), what)
        physics.set_supply_block_steps(1)
        rows.append((label, goal, new, getattr(measure_motion(physics, left, right), what)))
    return rows


def _row(label: str, value: str, reference: str, target: str) -> str:
    return f"| {label:<46} | {value:>13} | {reference:<30} | {target:<24} |"


def _x(seconds: float, simulated_s: float) -> str:
    return f"{simulated_s / seconds:.0f}x"


def main() -> None:
    """Print the benchmark table."""
    config = circle_config()
    duration_s = config.run_duration_s
    closed = max(run(config).summary["realtime_factor"] for _ in range(REPEATS))
    new_s, frames, loop_parts_s = min((frame_loop_s(config, SUPPLY_BLOCK_STEPS) for _ in range(REPEATS)),
                                      key=lambda result: result[0])
    old_s = min(frame_loop_s(config, 1)[0] for _ in range(REPEATS))
    step_us = physics_costs_us()
    render_ms, control_ms = frame_costs_ms()
    steps = round(duration_s / 0.002)
    mujoco_s = steps * step_us["mj_step"] * 1e-6
    floor_s = mujoco_s + loop_parts_s["camera (render, exposure)"] + loop_parts_s["controller (Follower.step)"]
    loop_parts_s["the rest: truck, kinematics, truth, loop"] = new_s - sum(loop_parts_s.values())
    start = start_up_costs_s()
    process = process_costs_s()
    run_s, loop_s = process["twin run circle"], process["twin run circle, loop"]
    sim_s = process["twin run circle, simulated"]
    solver = model_solver()
    glue_us = step_us["advance"] - step_us["mj_step"] - step_us["supply"] / SUPPLY_BLOCK_STEPS
    lines = [
        _row("twin (best of 3; 2 ms steps)", "value", "previous / floor", "target"),
        _row("-" * 46, "-" * 13, "-" * 30, "-" * 24),
        _row(f"closed loop, 30 s circle, 80x60, {CIRCLE_HZ:g} Hz, run()", f"{closed:.0f}x", "", "100x real time"),
        _row(f"  frame loop ({frames} frames)", _x(new_s, duration_s),
             f"{_x(old_s, duration_s)} previous; floor {_x(floor_s, duration_s)}", ""),
        *(_row(f"    {name}", f"{1e3 * seconds:.0f} ms", f"{100 * seconds / new_s:.0f} % of the loop", "")
          for name, seconds in loop_parts_s.items()),
        _row("      of the physics: mj_step alone", f"{1e3 * mujoco_s:.0f} ms", "", ""),
        _row("physics only (advance, circling)", _x(step_us["advance"] * 1e-6, 0.002),
             f"{_x(step_us['advance, previous'] * 1e-6, 0.002)} previous; floor "
             f"{_x(step_us['mj_step'] * 1e-6, 0.002)}", ""),
        _row(f"  per step: MuJoCo (mj_step alone, {solver})", f"{step_us['mj_step']:.1f} us", "its own floor", ""),
        _row(f"  per step: supply (a solve / {SUPPLY_BLOCK_STEPS} steps)", f"{step_us['supply'] / SUPPLY_BLOCK_STEPS:.2f} us",
             f"{step_us['supply']:.1f} us per step previous", ""),
        _row("  per step: Python glue", f"{glue_us:.2f} us",
             f"{step_us['advance, previous'] - step_us['mj_step'] - step_us['supply']:.1f} us previous", ""),
        *(_row(f"  mj_step with solver {name} (the model's: {solver})", f"{step_us[key]:.1f} us",
               f"{step_us[key] / step_us['mj_step']:.2f} x {solver}", "")
          for name in SOLVERS.values() if (key := f"mj_step {name}") in step_us),
        _row("render + exposure, 80x60", f"{render_ms:.2f} ms", "", ""),
        _row("controller step (paper preset)", f"{control_ms:.2f} ms", "", ""),
        _row("GL choice, MUJOCO_GL unset (in-process EGL)", f"{1e3 * start['egl check']:.0f} ms",
             f"{1e3 * start['egl probe child']:.0f} ms probe child previous", "0 ms when MUJOCO_GL set"),
        _row("world: first compile / cached", f"{1e3 * start['cached world']:.0f} ms",
             f"{1e3 * start['compile world']:.0f} ms compiled", ""),
        _row("renderer: pooled / new", f"{1e3 * start['pooled renderer']:.1f} ms",
             f"{1e3 * start['new renderer']:.0f} ms new", ""),
        _row("process: python -c pass / import twin", f"{process['import twin']:.2f} s",
             f"{process['python']:.2f} s python alone", ""),
        _row("process: import twin.run", f"{process['import twin.run']:.2f} s",
             f"mujoco {process['import mujoco']:.2f} s, filterpy {process['import filterpy']:.2f} s", ""),
        _row("process: twin --help", f"{process['twin --help']:.2f} s", "", "0.3 s"),
        _row(f"process: twin run circle --quiet ({sim_s:g} s, 10 Hz)", f"{run_s:.2f} s = {_x(run_s, sim_s)}",
             f"loop {loop_s:.2f} s, start-up {run_s - loop_s:.2f} s", "<= 0.75 s (40x)"),
    ]
    for label, goal, new, old in motion_rows():
        change = f"{100 * (new - old) / abs(old):+.3f} %" if abs(old) > 1e-6 else f"{new - old:+.4f}"
        lines.append(_row(f"open loop: {label}", f"{new:.4f}", f"{old:.4f} previous ({change})", goal))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
