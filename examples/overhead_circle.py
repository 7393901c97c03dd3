"""The 30 s circle's ``[circle.truck]`` and ``[circle.follower]`` tables from an overhead clip's detections.

    .venv/bin/python examples/overhead_circle.py CALIB.toml OVERHEAD_PIXELS.csv TRUCK_FROM_S TRUCK_TO_S \\
        FOLLOWER_FROM_S FOLLOWER_TO_S

Puts ``twin overhead-track``'s detections (``overhead_pixels.csv``) on the floor through the clip's camera and
ball plane, fits ``calibration.overhead.tracks.fit_circle`` to the truck's confident sightings (``MIN_CONFIDENCE``)
and the follower's points in the steady lap's video windows, and prints both tables for
``data/overhead/30sCircle.toml``. The sigmas combine the fit's standard error with the floor scale's
(``SCALE_SIGMA_FRAC``), the focal length's (``FOCAL_SIGMA_FRAC``), both relative, and, for the truck, the
ball plane's (``PLANE_SIGMA_M``: half the change of a refit with the plane that much lower and higher).
"""
from __future__ import annotations

import math
import sys

import numpy as np

from calibration.overhead import tracks as ov

MIN_CONFIDENCE = 0.6
"""The truck's sightings the fit takes: a ball blob at least this round."""
SCALE_SIGMA_FRAC = 0.022
"""The [[length]]s' standard error on the floor's scale."""
FOCAL_SIGMA_FRAC = 0.026
"""The focal length's +-40 of 1030 px."""
PLANE_SIGMA_M = 0.015
"""The ball plane's: +-4 px of the hubs' row, and one of the circle clip's hubs is hidden."""


def _fit(t_s: np.ndarray, xy: np.ndarray, keep: np.ndarray) -> ov.CircleFit:
    return ov.fit_circle(t_s[keep], xy[keep, 0], xy[keep, 1])


def _table(name: str, fit: ov.CircleFit, plane_radius_m: float = 0.0, plane_speed_mps: float = 0.0) -> str:
    rel = math.hypot(SCALE_SIGMA_FRAC, FOCAL_SIGMA_FRAC)
    radius_sigma = math.hypot(fit.radius_sigma_m, rel * fit.radius_m, plane_radius_m)
    speed_sigma = math.hypot(fit.speed_sigma_mps, rel * fit.speed_mps, plane_speed_mps)
    return "\n".join([
        f"[circle.{name}]", f"center_x_m = {fit.center_x_m:.3f}", f"center_y_m = {fit.center_y_m:.3f}",
        f"radius_m = {fit.radius_m:.3f}", f"radius_sigma_m = {radius_sigma:.3f}", f"speed_mps = {fit.speed_mps:.3f}",
        f"speed_sigma_mps = {speed_sigma:.3f}", f"yaw_rate_dps = {abs(fit.yaw_rate_dps):.1f}",
        f'direction = "{fit.direction}"', f"period_s = {360.0 / abs(fit.yaw_rate_dps):.1f}",
        f"rms_m = {fit.rms_m:.3f}", f"# {fit.points} points"])


def main(argv: list[str]) -> int:
    if len(argv) != 6:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    calibration = ov.load_calibration(argv[0])
    pixels = ov.read_table(argv[1], ov.PIXEL_COLUMNS)
    truck_from, truck_to, follower_from, follower_to = (float(a) for a in argv[2:6])
    t = pixels[:, 0]
    truck = (t >= truck_from) & (t <= truck_to) & (pixels[:, 4] >= MIN_CONFIDENCE)
    follower = (t >= follower_from) & (t <= follower_to) & (pixels[:, 7] > 0)
    fits = {}
    for dz in (-PLANE_SIGMA_M, 0.0, PLANE_SIGMA_M):
        tracks = ov.floor_tracks(pixels, calibration.camera, calibration.ball_height_m + dz)
        fits[dz] = (_fit(t, tracks[:, 1:3], truck), _fit(t, tracks[:, 4:6], follower))
    low, high = fits[-PLANE_SIGMA_M][0], fits[PLANE_SIGMA_M][0]
    print(_table("truck", fits[0.0][0], abs(high.radius_m - low.radius_m) / 2, abs(high.speed_mps - low.speed_mps) / 2))
    print()
    print(_table("follower", fits[0.0][1]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
