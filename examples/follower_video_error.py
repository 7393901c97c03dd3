"""What the follower's open-loop replay misses against its overhead-video track, term by term, and the floor.

    .venv/bin/python examples/follower_video_error.py RUN_DIR TRACK_DIR OFFSET_S CALIB.toml [SKIP_UNTIL_S]

TRACK_DIR holds ``twin overhead-track``'s ``overhead_track.csv`` and ``overhead_pixels.csv``. The replay is
``calibration.runs.replay_duties``'s drive of the logged duties (on a 0.02 s grid, the same duty schedule),
moved rigidly onto the video's follower (Kabsch, as ``twin replay-duties --overhead``). It prints:

- the video track's own scatter: each frame against a quadratic over the 0.5 s about it (itself left out);
- the RMS on all frames and on the clean ones (confidence >= ``MIN_CONFIDENCE``, within ``GLITCH_M`` of that
  fit, log time >= SKIP_UNTIL_S), after re-fitting a time offset, a distance factor (the replay's body-frame
  steps times a), a yaw factor (its heading change times b), and all three;
- the floor: the twin's own path taken as the truth, seen through the clip's camera with the video's own
  pixel residuals (resampled), focal length +-40 px, pitch +-0.5 deg, label ends +-1 px (the height re-set
  from the ``[[length]]``s, as shipped) and the offset +-0.1 s, then scored the same way.
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from calibration.overhead import tracks as ov  # noqa: E402
from calibration.runs.replay_duties import drive_logged_duties, logged_run  # noqa: E402

GRID_S = 0.02
MIN_CONFIDENCE = 0.6
GLITCH_M = 0.03
"""A frame this far from its own track's local fit is a detector glitch (the fit's scatter is 0.3-0.6 cm)."""
LOCAL_HALF_S = 0.25
FOCAL_SIGMA_PX, PITCH_SIGMA_DEG, LABEL_SIGMA_PX, OFFSET_SIGMA_S = 40.0, 0.5, 1.0, 0.1
DRAWS = 200


def dense_replay(run_dir: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The twin's (t_s, xy_m, yaw_deg) under the logged duties on a fine grid (duties held, zero before frame 0)."""
    _, t_s, left, right = logged_run(run_dir, "the replay needs the run's logged duties")
    grid_s = np.union1d(np.round(np.arange(0.0, t_s[-1] + 1e-9, GRID_S), 6), t_s)
    k = np.searchsorted(t_s, grid_s, side="right") - 1
    duty_l, duty_r = (np.where(k >= 0, d[np.maximum(k, 0)], 0.0) for d in (left, right))
    drive = drive_logged_duties(grid_s, duty_l, duty_r, render=False)
    return grid_s, np.column_stack([drive.x_m, drive.y_m]), drive.yaw_deg


def rebuilt_xy(xy_m: np.ndarray, yaw_deg: np.ndarray, distance: float, yaw: float) -> np.ndarray:
    """The path re-integrated with its body-frame steps times ``distance`` and its heading change times ``yaw``."""
    heading = np.radians(yaw_deg[:-1])
    step = np.diff(xy_m, axis=0)
    c, s = np.cos(heading), np.sin(heading)
    forward, left = c * step[:, 0] + s * step[:, 1], -s * step[:, 0] + c * step[:, 1]
    new = heading[0] + yaw * (heading - heading[0])
    moved = distance * np.column_stack([np.cos(new) * forward - np.sin(new) * left,
                                        np.sin(new) * forward + np.cos(new) * left])
    return np.vstack([xy_m[:1], xy_m[0] + np.cumsum(moved, axis=0)])


def rigid_rms_m(source_xy: np.ndarray, target_xy: np.ndarray) -> float:
    rotation, shift = ov.rigid_fit(source_xy, target_xy)
    return float(np.sqrt(np.mean(np.sum((source_xy @ rotation.T + shift - target_xy) ** 2, axis=1))))


def at_times(t_s: np.ndarray, xy_m: np.ndarray, query_s: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(query_s, t_s, xy_m[:, k], left=np.nan, right=np.nan) for k in (0, 1)])


def local_residual(t_s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Each value less a quadratic fitted to the others within ``LOCAL_HALF_S`` (NaN at the ends and gaps)."""
    out = np.full(len(t_s), np.nan)
    for i in range(len(t_s)):
        near = np.abs(t_s - t_s[i]) <= LOCAL_HALF_S
        near[i] = False
        if near.sum() >= 5 and t_s[near].min() < t_s[i] < t_s[near].max():
            out[i] = values[i] - np.polyval(np.polyfit(t_s[near] - t_s[i], values[near], 2), 0.0)
    return out


def main(argv: list[str]) -> int:
    run_dir, track_dir, offset_s, calib = argv[0], Path(argv[1]), float(argv[2]), ov.load_calibration(argv[3])
    skip_until_s = float(argv[4]) if len(argv) > 4 else 0.0
    tracks = ov.read_table(track_dir / "overhead_track.csv", ov.TRACK_COLUMNS)
    pixels = ov.read_table(track_dir / "overhead_pixels.csv", ov.PIXEL_COLUMNS)
    t_s, xy_m, yaw_deg = dense_replay(run_dir)
    _, log_t_s, _, _ = logged_run(run_dir, "")
    log_of_video_s = tracks[:, 0] - offset_s
    seen = np.isfinite(tracks[:, 4]) & (log_of_video_s >= log_t_s[0]) & (log_of_video_s <= log_t_s[-1])
    residual = {name: np.full(len(tracks), np.nan) for name in ("x", "y", "u", "v")}
    have = np.isfinite(tracks[:, 4])
    for name, column in (("x", tracks[:, 4]), ("y", tracks[:, 5]), ("u", pixels[:, 5]), ("v", pixels[:, 6])):
        residual[name][have] = local_residual(tracks[have, 0], column[have])
    off_fit_m = np.hypot(residual["x"], residual["y"])
    scatter = seen & np.isfinite(off_fit_m)
    scatter_cm = 100 * np.sqrt(np.mean(off_fit_m[scatter] ** 2))
    print(f"video track's own scatter about its 0.5 s local fit: {scatter_cm:.2f} cm RMS"
          f" ({np.std(residual['u'][scatter]):.2f}, {np.std(residual['v'][scatter]):.2f} px) over {scatter.sum()}")
    clean = seen & (tracks[:, 6] >= MIN_CONFIDENCE) & ~(off_fit_m > GLITCH_M) & (log_of_video_s >= skip_until_s)

    def score_m(select: np.ndarray, distance: float = 1.0, yaw: float = 1.0, shift_s: float = 0.0) -> float:
        query = tracks[:, 0] - offset_s - shift_s
        use = select & (query >= log_t_s[0]) & (query <= log_t_s[-1])
        return rigid_rms_m(at_times(t_s, rebuilt_xy(xy_m, yaw_deg, distance, yaw), query[use]), tracks[use, 4:6])

    for label, select in (("all frames", seen), ("clean frames", clean)):
        print(f"{label} ({select.sum()}): rigid {100 * score_m(select):.2f} cm")
        for name, free in (("offset", [2]), ("distance", [0]), ("yaw", [1]), ("all three", [0, 1, 2])):
            start = np.array([1.0, 1.0, 0.0])

            def cost(q: np.ndarray) -> float:
                p = start.copy()
                p[free] = q
                return score_m(select, *p)
            best = minimize(cost, start[free], method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-7})
            p = start.copy()
            p[free] = best.x
            print(f"  + {name:9s}: {100 * best.fun:5.2f} cm  (distance x{p[0]:.3f}, yaw x{p[1]:.3f}, "
                  f"offset {p[2]:+.2f} s)")
    floor_cm = 100 * np.array([perfect_twin_rms_m(tracks, seen, offset_s, calib, t_s, xy_m, residual, rng)
                               for rng in [np.random.default_rng(seed) for seed in range(DRAWS)]])
    print(f"floor (a perfect twin against this track, {DRAWS} draws): median {np.median(floor_cm):.2f} cm, "
          f"90 % {np.percentile(floor_cm, 90):.2f} cm")
    return 0


def perfect_twin_rms_m(tracks: np.ndarray, seen: np.ndarray, offset_s: float, calib: ov.RunCalibration,
                       t_s: np.ndarray, xy_m: np.ndarray, residual: dict, rng: np.random.Generator) -> float:
    """One draw: the twin's path, put where the video saw the follower, re-measured with the video's errors."""
    query = tracks[seen, 0] - offset_s
    rotation, shift = ov.rigid_fit(at_times(t_s, xy_m, query), tracks[seen, 4:6])
    truth_xy = xy_m @ rotation.T + shift
    camera = calib.camera
    seen_at_s = query + OFFSET_SIGMA_S * rng.standard_normal()
    inside = (seen_at_s >= t_s[0]) & (seen_at_s <= t_s[-1])
    height = np.full(inside.sum(), ov.FOLLOWER_POINT_HEIGHT_M)
    uv_px = camera.project(np.column_stack([at_times(t_s, truth_xy, seen_at_s[inside]), height]))
    noise = np.column_stack([residual["u"][seen], residual["v"][seen]])
    noise = noise[np.all(np.isfinite(noise), axis=1)]
    uv_px = uv_px + noise[rng.integers(0, len(noise), len(uv_px))]
    labels = [dataclasses.replace(label, a_px=tuple(np.add(label.a_px, LABEL_SIGMA_PX * rng.standard_normal(2))),
                                  b_px=tuple(np.add(label.b_px, LABEL_SIGMA_PX * rng.standard_normal(2))))
              for label in calib.lengths]
    other = dataclasses.replace(camera, focal_px=camera.focal_px + FOCAL_SIGMA_PX * rng.standard_normal(),
                                pitch_deg=camera.pitch_deg + PITCH_SIGMA_DEG * rng.standard_normal())
    other = dataclasses.replace(other, height_m=ov.height_for_lengths(other, labels))
    return rigid_rms_m(at_times(t_s, xy_m, query[inside]), other.to_floor(uv_px, ov.FOLLOWER_POINT_HEIGHT_M))


if __name__ == "__main__":
    if len(sys.argv) not in (5, 6):
        sys.exit(f"usage: {sys.argv[0]} RUN_DIR TRACK_DIR OFFSET_S CALIB.toml [SKIP_UNTIL_S]")
    try:
        sys.exit(main(sys.argv[1:]))
    except (OSError, ValueError, KeyError) as err:  # a missing or broken file, a bad number: one line
        sys.exit(f"{sys.argv[0]}: {err}")
