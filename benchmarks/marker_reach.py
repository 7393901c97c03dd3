"""How far the truck's ArUco cube is found, and how well it reads, by lens and resolution (Section VII).

    python -m benchmarks.marker_reach [--seeds N]

Renders the twin's onboard frames (``render_onboard``: the room's lights, the exposure, the sensor noise)
of the truck with its marker cube at known poses over a grid: ranges 0.3-1.5 m to the cube's centre, the
truck's heading -90..90 deg against the camera's, bearings at three columns across each lens's image,
``--seeds`` noise draws each. ``controller.marker.detect_marker`` reads each frame; its range, bearing and
heading are compared with the poses'. The table is ``out/bench/marker_reach.md``.
"""
from __future__ import annotations

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Optional  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.table import publish  # noqa: E402
from controller.lens import LENSES  # noqa: E402
from controller.marker import MarkerPose, detect_marker  # noqa: E402
from twin.sim.camera_config import CameraConfig  # noqa: E402
from twin.sim.leader_path_file import wrap_deg  # noqa: E402
from twin.sim.onboard_camera import render_onboard  # noqa: E402
from twin.sim.pose import Pose2D  # noqa: E402
from twin.sim.world import WorldOptions, camera_and_ball_offsets_m, marker_offset_m  # noqa: E402

RANGES_M = (0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5)
HEADINGS_DEG = (-90.0, -60.0, -30.0, 0.0, 30.0, 60.0, 90.0)
BEARING_COLUMNS = (0.2, 0.5, 0.8)
"""Where the cube's centre is put across the image, as shares of its width (through the lens's azimuth)."""
RESOLUTIONS = ((80, 60), (160, 120), (320, 240))
LENS_NAMES = tuple(LENSES)
REACH_SHARE = 0.8
"""A range is within reach when at least this share of its frames is detected."""
MARKER_WORLD = WorldOptions(marker=True)


def marker_poses(range_m: float, bearing_deg: float, heading_deg: float,
                 follower: Pose2D = Pose2D(0.0, 0.0, 0.0)) -> tuple[Pose2D, Pose2D]:
    """``follower`` and the truck whose cube centre is ``range_m`` from its camera at ``bearing_deg`` (clockwise),
    the truck heading ``heading_deg`` (counter-clockwise) against the follower."""
    camera_ahead_m, yaw = camera_and_ball_offsets_m()[0], math.radians(follower.yaw_deg)
    towards, truck_yaw = yaw - math.radians(bearing_deg), yaw + math.radians(heading_deg)
    cube_x = follower.x_m + camera_ahead_m * math.cos(yaw) + range_m * math.cos(towards)
    cube_y = follower.y_m + camera_ahead_m * math.sin(yaw) + range_m * math.sin(towards)
    ahead_m = marker_offset_m()
    return follower, Pose2D(cube_x - ahead_m * math.cos(truck_yaw), cube_y - ahead_m * math.sin(truck_yaw),
                            follower.yaw_deg + heading_deg)


def angle_error_deg(measured_deg: float, true_deg: float) -> float:
    """|measured - true|, wrapped to [0, 180]."""
    return abs(float(wrap_deg(measured_deg - true_deg)))


@dataclass(frozen=True)
class Trial:
    """One frame of the grid and what the detector made of it."""

    range_m: float
    bearing_deg: float
    heading_deg: float
    pose: Optional[MarkerPose]

    def heading_error_deg(self) -> float:
        """The size of the detected heading's error against the truth."""
        assert self.pose is not None
        return angle_error_deg(self.pose.heading_deg, self.heading_deg)

    def picked_heading_error_deg(self) -> float:
        """The error when a prediction picks the nearer of a single face's two headings."""
        assert self.pose is not None
        alternatives = [self.pose.heading_deg] + ([self.pose.heading_alt_deg] if self.pose.heading_alt_deg is not None
                                                  else [])
        return min(angle_error_deg(h, self.heading_deg) for h in alternatives)


def bearings_deg(lens_name: str, width_px: int, height_px: int) -> list[float]:
    """The azimuths of ``BEARING_COLUMNS`` on the image's middle row."""
    lens = LENSES[lens_name]
    return [lens.azimuth_deg(share * width_px - 0.5, 0.5 * height_px - 0.5, width_px, height_px)
            for share in BEARING_COLUMNS]


def run_grid(lens_name: str, width_px: int, height_px: int, seeds: int) -> list[Trial]:
    """Every frame of the grid for one lens and resolution."""
    camera = CameraConfig(width_px=width_px, height_px=height_px, lens=lens_name)
    trials = []
    for range_m in RANGES_M:
        for bearing_deg in bearings_deg(lens_name, width_px, height_px):
            for heading_deg in HEADINGS_DEG:
                follower, leader = marker_poses(range_m, bearing_deg, heading_deg)
                for seed in range(seeds):
                    frame = render_onboard(follower, leader, camera=camera, world=MARKER_WORLD, seed=seed)
                    trials.append(Trial(range_m, bearing_deg, heading_deg, detect_marker(frame, LENSES[lens_name])))
    return trials


def _percentiles(values: list[float]) -> str:
    return f"{np.median(values):.1f} / {np.percentile(values, 95):.1f}" if values else "-"


def reach_m(by_range: dict[float, float]) -> Optional[float]:
    """The farthest range up to which every range of the grid is detected in ``REACH_SHARE`` of its frames."""
    reach = None
    for range_m in RANGES_M:
        if by_range[range_m] < REACH_SHARE:
            break
        reach = range_m
    return reach


def table_rows(lens_name: str, size: tuple[int, int], trials: list[Trial]) -> tuple[str, str, str]:
    """One lens and resolution's rows of the three tables: the summary, the detected share and the heading
    error by range."""
    found = [t for t in trials if t.pose is not None]
    by_range = {r: float(np.mean([t.pose is not None for t in trials if t.range_m == r])) for r in RANGES_M}
    reach = reach_m(by_range)
    range_err = [100.0 * abs(t.pose.range_m / t.range_m - 1.0) for t in found]
    bearing_err = [abs(t.pose.bearing_deg - t.bearing_deg) for t in found]
    label = f"{lens_name} {size[0]}x{size[1]}"
    summary = (f"| {label} | {100.0 * len(found) / len(trials):.0f} % | "
               f"{'-' if reach is None else f'{reach:g} m'} | "
               f"{_percentiles([t.heading_error_deg() for t in found])} | "
               f"{_percentiles([t.picked_heading_error_deg() for t in found])} | "
               f"{_percentiles(range_err)} | {_percentiles(bearing_err)} |")
    detected = f"| {label} | " + " | ".join(f"{100.0 * by_range[r]:.0f}" for r in RANGES_M) + " |"
    heading = f"| {label} | " + " | ".join(
        _percentiles([t.heading_error_deg() for t in found if t.range_m == r]) for r in RANGES_M) + " |"
    return summary, detected, heading


def main() -> None:
    """Render the grid, detect the cube in every frame and publish out/bench/marker_reach.md."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=2, help="noise draws per pose (default 2)")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error(f"--seeds: must be >= 1, got {args.seeds}")
    start = time.perf_counter()
    rows = []
    for lens_name in LENS_NAMES:
        for size in RESOLUTIONS:
            rows.append(table_rows(lens_name, size, run_grid(lens_name, *size, args.seeds)))
    summaries, detected, heading = zip(*rows)
    frames = len(LENS_NAMES) * len(RESOLUTIONS) * len(RANGES_M) * len(BEARING_COLUMNS) * len(HEADINGS_DEG) * args.seeds
    text = "\n".join([
        f"marker reach: the 6 cm ArUco cube (DICT_4X4_50, 5 cm markers) in the twin's frames; {frames} frames, "
        f"{time.perf_counter() - start:.0f} s. Grid: ranges {', '.join(f'{r:g}' for r in RANGES_M)} m, headings "
        f"{HEADINGS_DEG[0]:g}..{HEADINGS_DEG[-1]:g} deg, bearings at {', '.join(f'{c:g}' for c in BEARING_COLUMNS)} "
        f"of the width, {args.seeds} noise seeds. Reach: the farthest range up to which every range is detected in "
        f">= {100 * REACH_SHARE:.0f} % of its frames. Errors over the detected frames, median / 95th percentile; "
        f"'picked': the nearer of a single face's two headings (what a tracker's prediction can choose).",
        "",
        "| lens, frame | detected | reach | heading error, deg | picked, deg | range error, % | bearing error, deg |",
        "|---|---:|---:|---:|---:|---:|---:|",
        *summaries,
        "",
        "Detected share (%) by range (m):",
        "",
        "| lens, frame | " + " | ".join(f"{r:g}" for r in RANGES_M) + " |",
        "|---|" + "---:|" * len(RANGES_M),
        *detected,
        "",
        "Heading error (deg, median / 95th percentile of its size) by range (m):",
        "",
        "| lens, frame | " + " | ".join(f"{r:g}" for r in RANGES_M) + " |",
        "|---|" + "---:|" * len(RANGES_M),
        *heading,
    ])
    publish("marker_reach", text)


if __name__ == "__main__":
    main()
