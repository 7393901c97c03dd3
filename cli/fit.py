"""``twin calibrate``, ``camera-fit``, ``motion-fit`` and ``lens-fit``: the fits to measurements (``calibration.fit``).

    twin calibrate [--measurements my_car_measured.toml] [--no-runs] [--fit-pair-lag] [--out p.toml] [--report c.json]
    twin camera-fit photos/ [--out params.toml]
    twin motion-fit run1/telemetry.csv run2/telemetry.csv [--out params.toml]
    twin lens-fit photos/ [--board 9x6] [--square-m 0.025] [--model fisheye] [--out lens.toml]

``add_commands(subparsers)`` adds them to the ``twin`` parser (``cli``); each sets ``handler(args) -> int``.
This module imports no MuJoCo at its top (``twin --help`` reads it): the handlers import what they use.
Bad input raises ``ValueError`` (or ``OSError``), which ``twin`` turns into one line and exit code 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Optional

from twin.sim.limits import MAX_SEED, check_seed


def _base(args: argparse.Namespace):
    """The controller's params (``--params`` on top of its preset line, else of ``--preset``) and the twin's
    (``--params``' ``[twin]``, else the model's)."""
    from twin.sim.chassis_params import model_chassis
    from twin.sim.command_params import command_params

    choice, physics = command_params(args.params, args.preset)
    return choice.params, physics or model_chassis()


def _add_base_options(parser: argparse.ArgumentParser, params_help: str) -> None:
    parser.add_argument("--preset", default="paper", help="controller preset the params start from (default paper)")
    parser.add_argument("--params", type=Path, help=params_help)


def _check_can_write(path: Optional[Path], option: str) -> None:
    """Refuse an output path whose folder is missing before any work is done, not after."""
    if path is not None and not path.parent.is_dir():
        raise ValueError(f"{option} {path}: no such folder {path.parent}")
    if path is not None and path.is_dir():
        raise ValueError(f"{option} {path}: is a folder, expected a file name")


def _print_written(out: Optional[Path], what: str) -> None:
    if out is not None:
        print(f"wrote {out} ({what})")


# ---------------------------------------------------------------- calibrate

def _calibrate(args: argparse.Namespace) -> int:
    from calibration.fit.calibrate import calibrate, write_params_file, write_report
    from calibration.fit.joint_parts import format_parts
    from calibration.fit.measurements import DEFAULT_MEASUREMENTS, load_measurements
    from calibration.fit.physics_fit import PAIR_LAG, PAIR_LAG_BOUND_S, UNEXPLAINED_SIGMA
    from calibration.fit.target_table import format_table
    from calibration.runs.replay_duties import bins_verdict, format_bins

    check_seed(args.seed, "--seed")
    _check_can_write(args.out, "--out")
    _check_can_write(args.report, "--report")
    measurements_path = args.measurements or DEFAULT_MEASUREMENTS
    measurements = load_measurements(measurements_path)
    if args.no_runs:
        measurements = dataclasses.replace(measurements, run=())
    params, start = _base(args)
    low, high = PAIR_LAG_BOUND_S
    if not low <= args.pair_lag <= high:
        raise ValueError(f"--pair-lag {args.pair_lag!r}: expected seconds in [{low:g}, {high:g}]")
    if args.fit_pair_lag and not measurements.run:
        raise ValueError("--fit-pair-lag: needs the file's [[run]] entries (the pair timing shows in their frames)")
    result = calibrate(measurements, params, start, progress=not args.quiet and sys.stderr.isatty(), seed=args.seed,
                       pair_lag_s=args.pair_lag, fit_pair_lag=args.fit_pair_lag)
    print(format_table(result.rows))
    for name, bins in result.run_bins.items():
        print(f"run {name}: its yaw rate against the fitted twin's under its logged duties, by duty pair")
        print(format_bins(bins))
        print(bins_verdict(bins))
    print(format_parts(result.parts))
    print("fitted [twin]: " + ", ".join(f"{name} = {getattr(result.physics, name):.4g} +- {sigma:.2g}"
                                        for name, sigma in result.fit.sigma.items() if name != PAIR_LAG)
          + f"; gear_static_friction_nm = {result.physics.gear_static_friction_nm:.4g} (from the dead band)")
    if PAIR_LAG in result.fit.sigma:
        print(f"fitted camera pair lag: {PAIR_LAG} = {result.fit.pair_lag_s:.4g} +- {result.fit.sigma[PAIR_LAG]:.2g} s "
              "(twin.sim.camera_config.CameraConfig; not in the params file)")
    missed = [row.measurement for row in result.rows if not row.within and not row.conflict]
    ruled_out = [row.measurement for row in result.rows if not row.within and row.conflict]
    print(f"{len(result.rows) - len(missed) - len(ruled_out)} of {len(result.rows)} within target"
          + (f"; off: {'; '.join(missed)}" if missed else "")
          + (f"; ruled out by the measurements themselves (see the notes): {'; '.join(ruled_out)}" if ruled_out else "")
          + f"; {result.fit.evaluations} twin evaluations, {result.wall_s:.1f} s")
    unexplained = result.fit.unexplained(measurements)
    if unexplained and result.fit.series:
        print(f"the fitted motors, gearbox friction, toe and grip leave {'; '.join(unexplained)} more than "
              f"{UNEXPLAINED_SIGMA:g} sigma off (the optimiser: {result.fit.message}): the recorded runs and these "
              "measurements pull apart (for the 2019 car: models/follower/README.md, \"The recorded runs against "
              "the spin test\"); --no-runs fits these measurements alone")
    elif unexplained:
        print(f"the fitted motors, gearbox friction and toe leave {'; '.join(unexplained)} more than "
              f"{UNEXPLAINED_SIGMA:g} sigma off (the optimiser: {result.fit.message}); the model's other values "
              "cannot make this car. Try another tyre_friction (now "
              f"{result.physics.tyre_friction:g}) in the [twin] table of a params file and run again with --params: "
              "a car slower on the straight than its spins suggest slips more on its floor and needs less")
    header = f"Written by `twin calibrate` from {measurements_path}" + (" without its runs." if args.no_runs else ".")
    if args.out is not None:
        write_params_file(args.out, result.params, result.physics, header)
    _print_written(args.out, "controller tables and [twin]")
    if args.report is not None:
        write_report(args.report, result)
    _print_written(args.report, "table and fitted parameters")
    return 0


# ---------------------------------------------------------------- camera and motion from real data

def _camera_fit(args: argparse.Namespace) -> int:
    from calibration.fit.calibrate import write_params_file
    from calibration.fit.camera_fit import fit_camera_folder

    _check_can_write(args.out, "--out")
    params, physics = _base(args)
    fit = fit_camera_folder(args.folder, params.perception)
    print(f"{fit.used} images used" + (f", ball not found in {', '.join(fit.skipped)}" if fit.skipped else ""))
    print(f"  alpha_x_deg_per_pct = {fit.alpha_x_deg_per_pct:.5f}   (Eq. 13; angle RMS {fit.angle_rms_deg:.2f} deg)")
    print(f"  beta0_deg           = {fit.beta0_deg:.4f}")
    print(f"  range_const_m       = {fit.range_const_m:.4f}   (Eq. 14; range RMS {fit.range_rms_m:.3f} m)")
    if args.out is not None:
        perception = dataclasses.replace(params.perception, alpha_x_deg_per_pct=fit.alpha_x_deg_per_pct,
                                         beta0_deg=fit.beta0_deg, range_const_m=fit.range_const_m)
        write_params_file(args.out, dataclasses.replace(params, perception=perception), physics,
                          f"Written by `twin camera-fit {args.folder}`.")
    _print_written(args.out, "camera constants in [perception]")
    return 0


def _motion_fit(args: argparse.Namespace) -> int:
    from calibration.fit.calibrate import write_params_file
    from calibration.fit.motion_fit import fit_motion_logs

    _check_can_write(args.out, "--out")
    params, physics = _base(args)
    applied = params.motion if params.tracker.apply_control else None
    fit = fit_motion_logs([str(p) for p in args.logs], params.motion.dead_band_duty, applied)
    s_r, s_d, s_theta = fit.sigma
    print(f"{fit.rows} frames above the dead band; the filter's rates "
          + ("plus the control it applied (tracker.apply_control)" if applied else "as logged (no control applied)"))
    print(f"  speed_full_mps    (s_R)     = {fit.speed_full_mps:.4f} +- {s_r:.4f}")
    print(f"  speed_decay       (s_d)     = {fit.speed_decay:.3f} +- {s_d:.3f}")
    print(f"  yaw_rate_full_dps (s_theta) = {fit.yaw_rate_full_dps:.2f} +- {s_theta:.2f}")
    if args.out is not None:
        motion = dataclasses.replace(params.motion, speed_full_mps=fit.speed_full_mps, speed_decay=fit.speed_decay,
                                     yaw_rate_full_dps=fit.yaw_rate_full_dps)
        write_params_file(args.out, dataclasses.replace(params, motion=motion), physics,
                          f"Written by `twin motion-fit` from {len(args.logs)} log(s).")
    _print_written(args.out, "motion constants in [motion]")
    return 0


def _lens_fit(args: argparse.Namespace) -> int:
    from calibration.fit.lens_fit import board_size, fit_lens_folder, write_lens_file

    _check_can_write(args.out, "--out")
    board = board_size(args.board)
    fit = fit_lens_folder(args.folder, board, args.square_m, args.model)
    lens = fit.lens
    print(f"board found in {len(fit.used)} of {len(fit.used) + len(fit.skipped)} photos"
          + (f" (not in {', '.join(fit.skipped)})" if fit.skipped else "") + f", {fit.width_px}x{fit.height_px} px")
    print(f"  {lens.model}: focal_per_width = {lens.focal_per_width:.5f} "
          f"(f = {lens.focal_per_width * fit.width_px:.2f} px), "
          f"hfov {lens.hfov_deg():.1f} deg, principal point at {lens.center_frac[0]:.4f}, {lens.center_frac[1]:.4f} "
          f"of the frame" + (f", k = {', '.join(f'{c:.5f}' for c in lens.k)}" if lens.model == "fisheye" else ""))
    print(f"  RMS reprojection error {fit.rms_px:.3f} px")
    if args.out is not None:
        write_lens_file(args.out, lens, f"Written by `twin lens-fit {args.folder}`: camera.lens or perception.lens "
                                        "may name this file.")
    _print_written(args.out, "[lens]")
    return 0


# ---------------------------------------------------------------- wiring

def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``calibrate``, ``camera-fit``, ``motion-fit`` and ``lens-fit``."""
    cal = subparsers.add_parser("calibrate", help="fit the twin to measurements, then the controller to the twin")
    cal.add_argument("--measurements", type=Path, help="measurements TOML (default: the report's Section III and "
                                                       "the 2019 car's two recorded runs)")
    cal.add_argument("--no-runs", action="store_true", help="leave out the file's [[run]] entries: Section III alone")
    _add_base_options(cal, "params file to start from: its [twin] table and controller tables")
    cal.add_argument("--out", type=Path, help="write the complete params file here")
    cal.add_argument("--report", type=Path, help="write the table and the fitted parameters as JSON here")
    cal.add_argument("--pair-lag", type=float, default=0.0,
                     help="the camera's pair timing the runs are driven with, s (CameraConfig.pair_lag_s; the 2019 "
                          "frames fit 0.05; default 0), or the start of its fit with --fit-pair-lag")
    cal.add_argument("--fit-pair-lag", action="store_true",
                     help="fit the pair timing with the runs (it moves where in the odometry's windows the twin's "
                          "heading is sampled)")
    cal.add_argument("--seed", type=int, default=0, help=f"seed of the camera renders' noise, 0-{MAX_SEED} (default 0)")
    cal.add_argument("--quiet", action="store_true", help="no progress bar")
    cal.set_defaults(handler=_calibrate)

    cam = subparsers.add_parser("camera-fit", help="Eq. 13-14 from photographs of the ball at measured places")
    cam.add_argument("folder", type=Path, help="folder of images and labels.csv (file, range_m, angle_deg)")
    _add_base_options(cam, "params file whose perception settings detect the ball (and that --out extends)")
    cam.add_argument("--out", type=Path, help="write a params file with the fitted camera constants")
    cam.set_defaults(handler=_camera_fit)

    mot = subparsers.add_parser("motion-fit", help="Eq. 5-6's s_R, s_d, s_theta from logged runs")
    mot.add_argument("logs", type=Path, nargs="+", help="telemetry.csv files (duties and the filter's rates)")
    _add_base_options(mot, "params file the runs were made with: its dead band selects the frames, and its "
                           "motion model is added back when its filter applied it (and that --out extends)")
    mot.add_argument("--out", type=Path, help="write a params file with the fitted motion constants")
    mot.set_defaults(handler=_motion_fit)

    lens = subparsers.add_parser("lens-fit", help="a camera lens (fisheye or pinhole) from chequerboard photographs")
    lens.add_argument("folder", type=Path, help="folder of photos (PNG or JPEG, one size) of a chequerboard")
    lens.add_argument("--board", default="9x6", help="the board's inner corners, COLSxROWS (default 9x6)")
    lens.add_argument("--square-m", type=float, default=0.025, help="side of one square, m (default 0.025)")
    lens.add_argument("--model", choices=("fisheye", "pinhole"), default="fisheye",
                      help="lens model: fisheye (Kannala-Brandt, cv2.fisheye) or pinhole (default fisheye)")
    lens.add_argument("--out", type=Path, help="write the lens file ([lens] table) here")
    lens.set_defaults(handler=_lens_fit)
