"""Fit the overhead cameras and measure the 30 s circle from `twin overhead-track`'s overhead_pixels.csv files.

    .venv/bin/python examples/overhead_fit.py CIRCLE_PIXELS.csv[=CALIB.toml] T0 T1 [OTHER_PIXELS.csv[=CALIB.toml] ...]

The circle clip's ball sightings between T0 and T1 s (the truck circling in view) give the focal
length (the circle is round), height and pitch; each other clip's sightings give its height and pitch
at that focal length (the same phone). With a clip's calibration TOML, its ``[[length]]`` labels check
that camera's scale and give the height that makes them true (``calibration.overhead.tracks.check_scale``,
``height_for_lengths``). Prints the numbers that go into data/overhead/*.toml (the pitch of a clip with
``[[seam]]`` labels comes from the floorboards instead: ``calibration.overhead.vanishing.pitch_from_seams``,
checked on loading; then the height from the ``[[length]]``s, ``height_for_lengths``).
"""
from __future__ import annotations

import sys

import numpy as np

from calibration.overhead import tracks as ov

MIN_CONFIDENCE = 0.6
"""Sightings used for the fits: round blobs only (motion blur and partial discs size the ball badly)."""


def sightings(path: str, t0_s: float = -np.inf, t1_s: float = np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pixels = ov.read_table(path, ov.PIXEL_COLUMNS)
    keep = (pixels[:, 4] >= MIN_CONFIDENCE) & (pixels[:, 0] >= t0_s) & (pixels[:, 0] <= t1_s)
    return pixels[keep, 0], pixels[keep, 1:3], pixels[keep, 3]


def print_scale(calib_path: str, camera: ov.FloorCamera) -> None:
    labels = ov.load_calibration(calib_path).lengths
    check = ov.check_scale(camera, labels)
    print(f"  known lengths: {check.ratio:.3f} +- {check.ratio_sigma:.3f} of true "
          f"({', '.join(f'{r:.2f}' for r in check.ratios)}); "
          f"height for them: {ov.height_for_lengths(camera, labels):.4f} m")


def main(argv: list[str]) -> int:
    circle_arg, t0_s, t1_s, *others = argv
    circle_path = circle_arg.split("=")[0]
    t, ball, diameter = sightings(circle_path, float(t0_s), float(t1_s))
    camera_fit, circle = ov.fit_focal_on_circle(t, ball, diameter)
    focal_px = camera_fit.camera.focal_px
    for name, arg in [("circle", circle_arg)] + [(p, p) for p in others]:
        path, _, calib = arg.partition("=")
        _, b, d = sightings(path) if name != "circle" else (t, ball, diameter)
        fit = ov.fit_height_pitch(b, d, focal_px)
        print(f"{name}: focal_px = {focal_px:.1f}, height_m = {fit.camera.height_m:.4f} +- {fit.height_sigma_m:.4f}, "
              f"pitch_deg = {fit.camera.pitch_deg:.3f} +- {fit.pitch_sigma_deg:.3f}; ball-height residual RMS "
              f"{100 * fit.rms_m:.1f} cm over {fit.sightings} sightings")
        if calib:
            print_scale(calib, fit.camera)
    for scale in (0.9, 1.0, 1.1):
        camera = ov.fit_height_pitch(ball, diameter, focal_px * scale).camera
        xy = camera.to_floor(ball, ov.BALL_CENTER_HEIGHT_M)
        c = ov.fit_circle(t, xy[:, 0], xy[:, 1])
        print(f"  focal x {scale:.1f}: radius {c.radius_m:.3f} +- {c.radius_sigma_m:.3f} m, speed {c.speed_mps:.3f} "
              f"+- {c.speed_sigma_mps:.3f} m/s, {c.yaw_rate_dps:+.1f} deg/s {c.direction}, centre "
              f"({c.center_x_m:.2f}, {c.center_y_m:.2f}) m, RMS {100 * c.rms_m:.1f} cm, {c.points} points")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
