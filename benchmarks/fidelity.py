"""The recorded runs' fidelity targets, each against its goal (``docs/fidelity.md``).

    python -m benchmarks.fidelity

1. The model against each part of one fit (``calibration.fit.joint_parts``): Section III's speeds (2 %) and
   spins (3 %), each recorded run's per-frame yaw rate (<= 6 deg/s RMS on its consistent frames, <= 8 on its
   pivot frames), replayed with the 2019 camera's pair lag, and, where the overhead videos are found
   (``$FOLLOWER_SHARED/data/real_runs/RUN/overhead.mp4``, else ``../shared`` beside the repository), the
   replayed follower against its video track (<= 5 cm RMS; the tracks are made into ``out/bench/tracks`` and
   made again when the clip's labels or the detector change).
2. The closed-loop re-enactments (``twin reenact``, seeds 0-4) against the recorded logs: visibility agreement,
   range, angle and duties RMS beside the values before the sheet's and the path's edges (2026-12-23), and the
   obscuration run's range RMS against 0.10 m.
"""
from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path
from typing import Optional

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads
from benchmarks.table import BENCH_DIR, publish, table_head, table_row  # noqa: E402
from calibration.fit.joint_parts import (  # noqa: E402
    FRAME_RMS_TARGET_DPS,
    PIVOT_RMS_TARGET_DPS,
    TRACK_RMS_TARGET_M,
    JointParts,
    joint_parts,
    mark,
)
from calibration.fit.measurements import Measurements, Run, load_measurements  # noqa: E402
from calibration.fit.physics_fit import observe  # noqa: E402
from calibration.fit.run_fit import load_series  # noqa: E402
from calibration.overhead import tracks as overhead  # noqa: E402
from calibration.runs.reenact import reenact  # noqa: E402
from controller.params import preset  # noqa: E402
from twin.sim.camera_config import PAIR_LAG_2019_S  # noqa: E402
from twin.sim.chassis_params import model_chassis  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OVERHEAD_CALIBRATIONS = REPO / "data" / "overhead"
TRACKS_DIR = BENCH_DIR / "tracks"
OBSCURATION_RANGE_GOAL_M = 0.10
REENACT_SEEDS = 5
"""The re-enactments' numbers are means over seeds 0-4: one seed's can turn on a single spurious sighting."""
BEFORE_2026_12_23 = {
    "leftTurnKalman": {"visibility_agreement": 0.967, "rms_range_m": 0.051, "rms_angle_deg": 0.72,
                       "rms_duty_left": 0.027, "rms_duty_right": 0.019},
    "sporadicObscurationNoKalman": {"visibility_agreement": 1.0, "rms_range_m": 0.223, "rms_angle_deg": 0.43,
                                    "rms_duty_left": 0.062, "rms_duty_right": 0.062},
}
"""``twin reenact`` over seeds 0-4 on the tree of 2026-12-23 (the instant sheet, the path's edge at the ball's
centre), measured 2026-12-24 on that tree."""
REENACT_ROWS = (("visibility_agreement", "visibility agreement", "%", 1), ("rms_range_m", "range RMS", "m", 3),
                ("rms_angle_deg", "angle RMS", "deg", 2), ("rms_duty_left", "duty RMS, left", "", 3),
                ("rms_duty_right", "duty RMS, right", "", 3))
"""The re-enactment's numbers (``Comparison.summary``'s keys): label, unit, digits."""


def shared_runs_dir() -> Optional[Path]:
    """Where the overhead videos are: ``$FOLLOWER_SHARED/data/real_runs``, else ``../shared/data/real_runs``."""
    root = os.environ.get("FOLLOWER_SHARED")
    runs = (Path(root) if root else REPO.parent / "shared") / "data" / "real_runs"
    return runs if runs.is_dir() else None


def video_track(run_name: str) -> Optional[tuple[Path, float]]:
    """The run's follower track from its overhead video (made once) and its log offset; None without the video."""
    runs, calibration_file = shared_runs_dir(), OVERHEAD_CALIBRATIONS / f"{run_name}.toml"
    if runs is None or not (runs / run_name / "overhead.mp4").is_file() or not calibration_file.is_file():
        return None
    calibration = overhead.load_calibration(calibration_file)
    if calibration.log_offset_s is None:
        return None
    path = TRACKS_DIR / run_name / "overhead_track.csv"
    inputs = [calibration_file, *Path(overhead.__file__).parent.glob("*.py")]  # the labels and the detector
    if not path.is_file() or path.stat().st_mtime < max(p.stat().st_mtime for p in inputs):
        pixels = overhead.track_pixels(runs / run_name / "overhead.mp4", calibration)
        path.parent.mkdir(parents=True, exist_ok=True)
        overhead.write_table(path, overhead.TRACK_COLUMNS,
                             overhead.floor_tracks(pixels, calibration.camera, calibration.ball_height_m))
    return path, calibration.log_offset_s


def with_video(run: Run) -> Run:
    """``run`` with its overhead-video track, when the video is found."""
    found = video_track(run.path.name)
    if found is None:
        return run
    # the track's sigma weighs nothing here: the model is evaluated, not fitted
    return dataclasses.replace(run, overhead_track=found[0], video_offset_s=found[1], sigma_track_m=TRACK_RMS_TARGET_M)


def model_parts(measurements: Measurements) -> JointParts:
    """The model's residual on each part, its runs replayed with ``PAIR_LAG_2019_S``."""
    measurements = dataclasses.replace(measurements, run=tuple(with_video(run) for run in measurements.run))
    params = preset("paper")
    series = [load_series(run, params.perception) for run in measurements.run]
    observation = observe(model_chassis(), measurements, params.steering, series, pair_lag_s=PAIR_LAG_2019_S)
    return joint_parts(measurements, observation, series)


def parts_rows(parts: JointParts) -> list[str]:
    """Section III's rows, then each run's per-frame and video rows."""
    lines = table_head(f"the model, each part (pair lag {parts.pair_lag_s:g} s)", "measured")
    for r in parts.section3:
        lines.append(table_row(f"  Section III {r.measurement}", f"{r.twin:.4g} {r.unit}",
                               f"{r.target:g} ({r.error_text})", f"{r.allowed_text}: {mark(r.within)}"))
    for p in parts.runs:
        lines.append(table_row(f"  {p.name}, per-frame yaw ({p.frames} frames)", f"{p.yaw_rms_dps:.1f} deg/s",
                               "twin's true heading", f"<= {FRAME_RMS_TARGET_DPS:g} deg/s: {mark(p.yaw_within)}"))
        if p.pivot_frames:
            lines.append(table_row(f"  {p.name}, pivot frames ({p.pivot_frames})", f"{p.pivot_yaw_rms_dps:.1f} deg/s",
                                   "twin's true heading",
                                   f"<= {PIVOT_RMS_TARGET_DPS:g} deg/s: {mark(p.pivot_within)}"))
        video = (("no video found", "-") if p.track_within is None else
                 (f"{100 * p.track_rms_m:.1f} cm", f"<= {100 * TRACK_RMS_TARGET_M:g} cm: {mark(p.track_within)}"))
        lines.append(table_row(f"  {p.name}, follower vs video ({p.track_frames})", video[0],
                               "after the best rigid move", video[1]))
    return lines


def reenact_rows(measurements: Measurements) -> list[str]:
    """Each recorded run re-enacted (seeds 0-4, ``flown2019``) against its log, beside the values of 2026-12-23."""
    lines = table_head(f"twin reenact, mean of seeds 0-{REENACT_SEEDS - 1}", "2026-12-23")
    with tempfile.TemporaryDirectory(prefix="bench-reenact-") as tmp:
        for run in measurements.run:
            seeds = [reenact(run.path, Path(tmp) / f"{run.path.name}-{seed}", seed=seed)[1].summary()
                     for seed in range(REENACT_SEEDS)]
            numbers = {key: sum(s[key] for s in seeds) / len(seeds) for key, *_ in REENACT_ROWS}
            before = BEFORE_2026_12_23.get(run.path.name, {})
            for key, label, unit, digits in REENACT_ROWS:
                scale = 100.0 if unit == "%" else 1.0
                was = f"{scale * before[key]:.{digits}f}" if key in before else "-"
                goal = (f"<= {OBSCURATION_RANGE_GOAL_M:g} m (not reachable)" if key == "rms_range_m"
                        and "Obscuration" in run.path.name else "no worse")
                lines.append(table_row(f"  {run.path.name}, {label}", f"{scale * numbers[key]:.{digits}f} {unit}",
                                       was, goal))
    return lines


def main() -> None:
    """Print the fidelity tables."""
    measurements = load_measurements()
    lines = parts_rows(model_parts(measurements)) + [""] + reenact_rows(measurements)
    publish("fidelity", "\n".join(lines))


if __name__ == "__main__":
    main()
