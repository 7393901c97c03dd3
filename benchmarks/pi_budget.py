"""The Pi Zero W's frame budget: each design's per-frame cost on this machine, and the rate a Pi would reach.

    python -m benchmarks.pi_budget [--repeat N]

The frames are the twin's: the first seconds of the left turn, the marker cube on the truck, through each
lens at 80x60, 160x120, 320x240, 480x360 and 640x480 (the pinhole's 640x480 also calibrate the Pi's speed). Timed on one
core here: the ball's perception (``controller.perception.detect``, Eq. 9-15, with the report's Eq. 13-14 and
lens-aware), the marker (``controller.marker.detect_marker``) and each design's whole controller step.

The Pi's frame period is an estimate: the 2019 car's own median frame interval at 80x60 (its logs in
``data/real_runs``), plus the design's extra cost over the report's Follower at 80x60 times ``R``, the Pi's
slowness against this machine. ``R`` is measured on ArUco itself: Jones and Hauert (2023) time the standard
ArUco library at 640x480 on a Pi Zero at a fifth of their Frappe's 60 Hz (``PI_ARUCO_640_S``), against
``detect_marker`` on 640x480 frames here. 7-Zip's single-core rating (``PI_ZERO_7ZIP_MIPS`` against this
core's clock, the rating's own normalisation) is the cross-check: a lower bound of ``R`` for scalar code.
"""
from __future__ import annotations

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads

import argparse  # noqa: E402
import itertools  # noqa: E402
import statistics  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Callable, Optional, Sequence  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.controller import per_call_us  # noqa: E402
from benchmarks.table import publish, table_head, table_row  # noqa: E402
from calibration.runs.domain_gap import SHIPPED_RUNS  # noqa: E402
from controller.lens import LENSES as LENS_PRESETS  # noqa: E402
from controller.lens import get_lens  # noqa: E402
from controller.loader import load  # noqa: E402
from controller.marker import detect_marker  # noqa: E402
from controller.params import REPORT_LENS, Params, params_from_dict, preset  # noqa: E402
from controller.perception import detect  # noqa: E402
from controller.runlog import load_run  # noqa: E402
from twin.run import RunConfig, run  # noqa: E402
from twin.scenario.catalog import get_scenario  # noqa: E402
from twin.sim.camera_config import MODEL_LENS, CameraConfig  # noqa: E402
from twin.sim.leader_config import LeaderConfig  # noqa: E402

RESOLUTIONS = ((80, 60), (160, 120), (320, 240), (480, 360), (640, 480))
LENSES = tuple(LENS_PRESETS)
"""Today's camera and the two fisheyes (``controller.lens.LENSES``)."""
CALIBRATION_WIDTH_PX = 640
PI_ARUCO_640_S = 5.0 / 60.0
"""The standard ArUco library on a Pi Zero at 640x480: S. Jones and S. Hauert, "Frappe: fast fiducial detection
on low cost hardware", J. Real-Time Image Processing 20:119 (2023): Frappe exceeds 60 Hz there, "five times
faster than the standard ArUco library", so 12 Hz, 83 ms a frame."""
PI_ZERO_7ZIP_MIPS = 450.0
"""7-Zip's single-core LZMA rating of the Pi Zero's ARM1176 at 1000 MHz (T. Kaiser, "A quick look at RPi Zero 2 W",
github.com/ThomasKaiser/Knowledge, 2021). 7-Zip normalises its rating so that a modern x86 core rates about its
clock in MHz (7-Zip's ``b`` command documentation): this machine's core is rated at its clock."""
CAMERA_MAX_HZ = 30.0
"""The camera's own limit here: the twin's fastest frame rate (``CameraConfig``); the Pi camera's OV5647 streams
60-90 fps in its binned modes, so it never binds first."""
MIN_RATE_HZ = 5.0
"""Section V: the car ran at 5-15 Hz; a design the Pi cannot run at this rate is reported as such."""
FRAMES_S = 6.0
"""Seconds of the left turn rendered per lens and resolution: the truck ahead, then turning away."""
HEADING_FOLLOWER = "controller.heading_follower:make"


@dataclass(frozen=True)
class Design:
    """What the car runs per frame: its lens, perception, marker and tracker, at one resolution."""

    name: str
    lens: str
    width_px: int
    height_px: int
    marker: bool


MARKER_RESOLUTION = {"pinhole50": (320, 240), "fisheye120": (480, 360), "fisheye160": (480, 360)}
"""The smallest frame where the 6 cm cube is read at the 0.6-0.7 m the car keeps (``python -m
benchmarks.marker_reach``: at 320x240 the pinhole reads it to 1.2 m, the fisheyes only to 0.4-0.5 m; at 480x360 a
fisheye reads it on 76-100 % of the frames that see the ball in the left turn and the obscuration, seed 1)."""
DESIGNS = tuple(Design(f"{lens}{'-marker' if marker else ''}", lens,
                       *(MARKER_RESOLUTION[lens] if marker else (80, 60)), marker)
                for marker in (False, True) for lens in LENSES)
"""The study's car designs (``sweeps/future_work.toml``): today's car, the two fisheyes, each with and without
the marker and the heading-aware tracker."""


@dataclass(frozen=True)
class Budget:
    """How fast a Pi Zero W runs a design, estimated from its cost here."""

    period_s: float
    rate_hz: float
    latency_s: float

    @property
    def runs(self) -> bool:
        return self.rate_hz >= MIN_RATE_HZ


def pi_budget(cost_s: float, base_cost_s: float, ratio: float, base_period_s: float, base_latency_s: float,
              max_hz: float = CAMERA_MAX_HZ) -> Budget:
    """A design's frame period, rate and command latency on the Pi: the 2019 car's, plus ``ratio`` times the cost
    the design adds here over the 2019 car's perception and filter (``cost_s - base_cost_s``).

    Args:
        cost_s: the design's controller step here, seconds per frame.
        base_cost_s: the report's Follower at 80x60 here (what the 2019 car's period already holds).
        ratio: the Pi's time over this machine's for the same work.
        base_period_s: the 2019 car's frame interval; base_latency_s: the twin's latency fitted to it.
        max_hz: the camera's limit.
    """
    extra_s = ratio * (cost_s - base_cost_s)
    period_s = max(base_period_s + extra_s, 1.0 / max_hz)
    return Budget(period_s, 1.0 / period_s, max(base_latency_s + extra_s, 0.0))


def perception_lens_of(lens: str) -> str:
    """``PerceptionParams.lens`` of a camera with ``lens``: Eq. 13-14 as printed for today's, else the lens itself."""
    return REPORT_LENS if lens == MODEL_LENS else lens


def with_perception_lens(params: Params, lens: str) -> Params:
    return params_from_dict({"perception": {"lens": lens}}, base=params)


def rendered_frames(lens: str, width_px: int, height_px: int, seconds: float = FRAMES_S) -> np.ndarray:
    """(N, H, W, 3) frames the twin renders through ``lens`` in the left turn's first ``seconds``, cube on the truck."""
    params = with_perception_lens(preset("paper"), perception_lens_of(lens))
    config = RunConfig(get_scenario("left-turn"), params, CameraConfig(width_px=width_px, height_px=height_px,
                                                                       lens=lens),
                       duration_s=seconds, save_frames=True, leader=LeaderConfig(marker=True))
    return np.array(run(config).frames)


def cycling(frames: np.ndarray, fn: Callable[[np.ndarray], object]) -> Callable[[], object]:
    """``fn`` on the frames one after another, round and round."""
    source = itertools.cycle(frames)
    return lambda: fn(next(source))


def step_us(frames: np.ndarray, spec: Optional[str], params: Params, repeat: int) -> float:
    """A controller's whole step per frame (the built-in Follower when ``spec`` is None), 0.1 s apart."""
    controller = load(spec or "controller.follower:Follower", params)[0]
    clock = itertools.count()
    return per_call_us(cycling(frames, lambda frame: controller.step(frame, 0.1 * next(clock))), repeat)


def frame_interval_2019_s() -> float:
    """The 2019 car's median frame interval at 80x60 over its shipped logs (Section V: 5-15 Hz)."""
    return statistics.median(float(d) for name in ("leftTurnKalman", "sporadicObscurationNoKalman")
                             for d in np.diff(load_run(SHIPPED_RUNS / name).log["t_s"]))


def host_mhz() -> float:
    """This core's clock (``/proc/cpuinfo``), the 7-Zip rating it would have."""
    with open("/proc/cpuinfo", encoding="utf-8") as file:
        return max(float(line.split(":")[1]) for line in file if line.startswith("cpu MHz"))


def measure(repeat: int) -> dict:
    """Every cost of the tables, in microseconds per frame here, and the basis of the estimate."""
    paper = preset("paper")
    costs: dict[tuple[str, str, int], float] = {}
    for lens, (w, h) in itertools.product(LENSES, RESOLUTIONS):  # one stack of frames in memory at a time
        shots = rendered_frames(lens, w, h)
        perception = with_perception_lens(paper, perception_lens_of(lens))
        costs["detect", lens, w] = per_call_us(cycling(shots, lambda f, p=perception: detect(f, p)), repeat)
        costs["marker", lens, w] = per_call_us(cycling(shots, lambda f, lens=get_lens(lens): detect_marker(f, lens)),
                                               repeat)
        costs["follower", lens, w] = step_us(shots, None, perception, repeat)
        costs["heading", lens, w] = step_us(shots, HEADING_FOLLOWER, perception, repeat)
    real = np.asarray(load_run(SHIPPED_RUNS / "leftTurnKalman").camera)
    costs["detect", "2019 frames", 80] = per_call_us(cycling(real, lambda f: detect(f, paper)), repeat)
    return {"costs": costs, "aruco_640_us": costs["marker", MODEL_LENS, CALIBRATION_WIDTH_PX],
            "interval_2019_s": frame_interval_2019_s(), "host_mhz": host_mhz()}


def design_cost_us(costs: dict, design: Design) -> float:
    return costs["heading" if design.marker else "follower", design.lens, design.width_px]


def format_tables(measured: dict) -> str:
    costs, interval_s = measured["costs"], measured["interval_2019_s"]
    ratio = PI_ARUCO_640_S / (measured["aruco_640_us"] * 1e-6)
    ratio_7zip = measured["host_mhz"] / PI_ZERO_7ZIP_MIPS
    base_us = costs["follower", MODEL_LENS, 80]
    latency_s = CameraConfig().latency_s
    lines = ["pi_budget: microseconds per frame on this machine (one core, the twin's frames of the left turn; the "
             "ball's perception is Eq. 13-14 as printed through the pinhole, lens-aware through a fisheye)", "",
             "| frame | lens | ball (detect) | marker (detect_marker) | Follower step | heading follower step |",
             "|---|---|---:|---:|---:|---:|"]
    for w, h in RESOLUTIONS:
        for lens in LENSES:
            lines.append(f"| {w}x{h} | {lens} | " + " | ".join(f"{costs[part, lens, w]:.0f}" for part in
                                                              ("detect", "marker", "follower", "heading")) + " |")
    real_us = costs["detect", "2019 frames", 80]
    lines += ["", f"The ball's perception on the 2019 car's own frames (80x60): {real_us:.0f} us. ArUco at 640x480: "
                  f"{measured['aruco_640_us']:.0f} us here, {PI_ARUCO_640_S * 1e3:.0f} ms on a Pi Zero (Jones and "
                  "Hauert 2023).", ""]
    lines += [f"The Pi's time over this machine's, R: {ratio:.0f} from ArUco at 640x480 (used); "
                  f"{ratio_7zip:.1f} from 7-Zip's single-core rating ({PI_ZERO_7ZIP_MIPS:.0f} MIPS against "
                  f"{measured['host_mhz']:.0f} MHz here; a lower bound). The 2019 car's median frame interval: "
                  f"{interval_s * 1e3:.1f} ms ({1 / interval_s:.1f} Hz), of which its perception and filter are "
                  f"~{ratio * base_us * 1e-3:.1f} ms at R; the rest is capture, logging and the on-screen record.", ""]
    lines += table_head(f"design on a Pi Zero W (goal: >= {MIN_RATE_HZ:g} Hz)", "step here; Pi period; latency")
    for design in DESIGNS:
        cost_us = design_cost_us(costs, design)
        budget = pi_budget(cost_us * 1e-6, base_us * 1e-6, ratio, interval_s, latency_s)
        optimistic = pi_budget(cost_us * 1e-6, base_us * 1e-6, ratio_7zip, interval_s, latency_s)
        verdict = "runs" if budget.runs else f"CANNOT RUN at {MIN_RATE_HZ:g} Hz"
        lines.append(table_row(f"{design.name} {design.width_px}x{design.height_px}", f"{budget.rate_hz:.1f} Hz",
                               f"{cost_us / 1e3:.2f} ms; {budget.period_s * 1e3:.0f} ms; {budget.latency_s:.3f} s",
                               f"{verdict} ({optimistic.rate_hz:.1f} Hz at R {ratio_7zip:.1f})"))
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.pi_budget", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="batches per measurement (median taken)")
    args = ap.parse_args(argv)
    publish("pi_budget", format_tables(measure(args.repeat)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
