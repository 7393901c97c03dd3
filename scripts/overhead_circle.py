"""The 30 s circle's ``[circle.truck]`` and ``[circle.follower]`` tables from an overhead track.

    .venv/bin/python scripts/overhead_circle.py OVERHEAD_TRACK.csv TRUCK_FROM_S TRUCK_TO_S FOLLOWER_FROM_S FOLLOWER_TO_S

Fits ``calibration.overhead.fit_circle`` to the truck's confident sightings (``MIN_CONFIDENCE``) and the
follower's points in the steady lap's video windows, and prints both tables for ``data/overhead/30sCircle.toml``.
The sigmas combine the fit's standard error with the floor scale's (``SCALE_SIGMA_FRAC``: the [[length]]s'
standard error) and the focal length's (``FOCAL_SIGMA_FRAC``: +-40 of 1030 px), both relative.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from calibration import overhead as ov

MIN_CONFIDENCE = 0.6
SCALE_SIGMA_FRAC = 0.022
FOCAL_SIGMA_FRAC = 0.026


def _table(name: str, fit: ov.CircleFit) -> str:
    rel = math.hypot(SCALE_SIGMA_FRAC, FOCAL_SIGMA_FRAC)
    radius_sigma = math.hypot(fit.radius_sigma_m, rel * fit.radius_m)
    speed_sigma = math.hypot(fit.speed_sigma_mps, rel * fit.speed_mps)
    return "\n".join([
        f"[circle.{name}]", f"center_x_m = {fit.center_x_m:.3f}", f"center_y_m = {fit.center_y_m:.3f}",
        f"radius_m = {fit.radius_m:.3f}", f"radius_sigma_m = {radius_sigma:.3f}", f"speed_mps = {fit.speed_mps:.3f}",
        f"speed_sigma_mps = {speed_sigma:.3f}", f"yaw_rate_dps = {abs(fit.yaw_rate_dps):.1f}",
        f'direction = "{fit.direction}"', f"period_s = {360.0 / abs(fit.yaw_rate_dps):.1f}",
        f"rms_m = {fit.rms_m:.3f}", f"# {fit.points} points"])


def main(argv: list[str]) -> int:
    tracks = ov.read_table(argv[0], ov.TRACK_COLUMNS)
    truck_from, truck_to, follower_from, follower_to = (float(a) for a in argv[1:5])
    t = tracks[:, 0]
    truck = (t >= truck_from) & (t <= truck_to) & (tracks[:, 3] >= MIN_CONFIDENCE)
    follower = (t >= follower_from) & (t <= follower_to) & (tracks[:, 6] > 0)
    print(_table("truck", ov.fit_circle(t[truck], tracks[truck, 1], tracks[truck, 2])))
    print()
    print(_table("follower", ov.fit_circle(t[follower], tracks[follower, 4], tracks[follower, 5])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
