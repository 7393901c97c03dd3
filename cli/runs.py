"""``twin replay-duties``, ``reenact`` and ``make-scenario``: recorded runs on the twin (``calibration.runs``).

    twin replay-duties data/real_runs/leftTurnKalman --out out/replay_ltk [--params my_car.toml]
    twin reenact data/real_runs/leftTurnKalman --out out/reenact_ltk --video
    twin make-scenario data/real_runs/leftTurnKalman --name left-turn-2019

``replay-duties`` writes ``replay.csv``, ``by_duty.csv`` and ``replay.png`` and prints the table by duty
pair; ``reenact`` writes the twin's run folder ``OUT/twin`` and, beside it, ``leader_path.csv``,
``compare.csv``, ``compare.png``, ``reenact.json`` (and ``reenact.mp4``); ``make-scenario`` writes a
scenario file. Bad input raises ``ValueError``, which ``twin`` turns into one line and exit code 2.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Optional

from cli.controller_option import add_controller_option
from twin.sim.limits import MAX_SEED, MAX_SEED_RUNS, check_seed
from twin.sim.pose import Pose2D

if TYPE_CHECKING:
    from calibration.runs.ball_disc import RangeScale
    from calibration.runs.reenact import Reenactment


def _seed(text: str) -> int:
    try:
        return check_seed(int(text), "seed")
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected a whole number in 0-{MAX_SEED}, got {text[:40]!r}") from err


def _seed_runs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= MAX_SEED_RUNS:
        raise argparse.ArgumentTypeError(f"expected a whole number in 1-{MAX_SEED_RUNS}, got {text[:40]!r}")
    return value


def _span_text(spans: list) -> str:
    return ", ".join(f"{start:.2f} s for {length:.2f} s" for start, length in spans) or "none"


def _scale_text(scale: RangeScale) -> str:
    """The range scale and where it came from (``calibration.runs.ball_disc.RangeScale``)."""
    why = {"frames": f"the ball's disc over {scale.frames} of the run's frames",
           "given": "--range-scale", "no frames": "the run has no frames to measure it on",
           "few frames": f"{scale.frames} frame(s) with a disc: too few to measure it"}[scale.source]
    return f"{scale.scale:.3f} ({why})"


def _claims(args: argparse.Namespace, out: Path) -> int:
    import csv

    from calibration.runs.reenact import CLAIM_COLUMNS, claims_text, prepare, seed_runs, with_sheet_speed
    from controller.runfolder import RunFolder

    reenactment, _ = prepare(args.run_dir, params_file=args.params, preset_name=args.preset,
                             leader_path_csv=args.leader_path, range_scale_given=args.range_scale,
                             pair_lag_s=args.pair_lag)
    reenactment = with_sheet_speed(reenactment, args.sheet_speed)
    rows = seed_runs(reenactment, args.seeds)
    lines = [f"{args.run_dir} re-enacted over seeds 0-{args.seeds - 1} ({reenactment.params_source}, physics "
             f"{'model' if reenactment.physics is None else '[twin] table'}, truck path from the "
             f"{reenactment.path_source}"
             + ("" if reenactment.range_scale is None else f", logged range x {_scale_text(reenactment.range_scale)}")
             + ")", *claims_text(rows)]
    with RunFolder(out, clears=("claims.csv", "claims.md")) as folder:
        with open(folder.part(out / "claims.csv"), "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, CLAIM_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        folder.part(out / "claims.md").write_text("\n\n".join(lines) + "\n", encoding="utf-8")
        folder.commit()
    print("\n".join(lines))
    print(f"wrote {out / 'claims.csv'}, {out / 'claims.md'}")
    return 0


def _sheet_speed(text: str) -> object:
    from calibration.runs.sheet_fit import check_sheet_speed  # light: no MuJoCo before the GL backend is chosen

    try:
        return check_sheet_speed(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _sheet_text(reenactment: Reenactment) -> str:
    """The sheet's speed and where it came from (``calibration.runs.reenact.with_sheet_speed``)."""
    speed, fit = reenactment.scenario.sheet_speed_mps, reenactment.sheet_fit
    small = len(getattr(reenactment.scenario, "ball_too_small_s", ()))
    if speed is None:
        return "sheet: up and down in an instant"
    text = f"sheet: slides at {speed:.3f} m/s ({reenactment.sheet_speed_source}"
    if fit is not None:
        text += (f" on {len(fit.frames)} frames next to its spans, {fit.tied_mps[0]:.3f}-{fit.tied_mps[1]:.3f} m/s "
                 f"as good; mask area RMS {fit.score_px2 ** 0.5:.1f} px, instant {fit.instant_score_px2 ** 0.5:.1f} px")
    text += ")"
    if small:
        text += (f"; in an instant over {small} of the {len(reenactment.scenario.sheet_raised_s)} spans, where the "
                 "car's mask kept a ball too small to count (Eq. 12), not the sheet")
    return text


def _controller_spec(text: Optional[str]) -> Optional[str]:
    """``--controller``'s spec resolved (its file made absolute), or None; one line when it cannot be found."""
    if text is None:
        return None
    from controller.loader import resolve

    return resolve(text).spec


def _reenact(args: argparse.Namespace) -> int:
    from calibration.runs.reenact import reenact, summary

    out = args.out or Path("out") / "reenact" / Path(args.run_dir).resolve().name
    if args.seeds is not None:
        return _claims(args, out)
    reenactment, compared = reenact(args.run_dir, out, params_file=args.params, preset_name=args.preset,
                                    leader_path_csv=args.leader_path, seed=args.seed,
                                    range_scale_given=args.range_scale, video=args.video,
                                    progress=not args.quiet and sys.stderr.isatty(),
                                    controller=_controller_spec(args.controller), sheet_speed=args.sheet_speed,
                                    pair_lag_s=args.pair_lag)
    s = summary(reenactment, compared)
    print(f"{args.run_dir}: re-enacted with {s['params']} (filter {'on' if s['kalman'] else 'off'}), physics "
          f"{s['physics']}, truck path from the {s['leader_path']}, seed {s['seed']}")
    if reenactment.range_scale is not None:
        print(f"ball placed at the logged range x {_scale_text(reenactment.range_scale)}")
    if s["pair_lag_s"]:
        print(f"frames in pairs: the second captured {s['pair_lag_s']:g} s before its logged time")
    if reenactment.scenario.sheet_raised_s:
        print(_sheet_text(reenactment))
    print(f"visibility agrees on {100 * s['visibility_agreement']:.1f} % of {s['frames']} frames; "
          f"both see the ball in {s['both_visible_frames']}")
    print(f"blind spans: real {_span_text(s['real_blind_spans'])}; twin {_span_text(s['twin_blind_spans'])}")
    print(f"RMS over frames both see: range {s['rms_range_m']:.3f} m, angle {s['rms_angle_deg']:.2f} deg, "
          f"duty left {s['rms_duty_left']:.3f}, right {s['rms_duty_right']:.3f}")
    print(f"final range: real {s['real_final_range_m']:.2f} m, twin {s['twin_final_range_m']:.2f} m")
    print(f"wrote {out}")
    return 0

def _start(text: str) -> Pose2D:
    try:
        x_m, y_m, yaw_deg = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,YAW_DEG (m, m, deg), got {text!r}") from None
    if not all(math.isfinite(v) for v in (x_m, y_m, yaw_deg)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return Pose2D(x_m, y_m, yaw_deg)


def _replay_duties(args: argparse.Namespace) -> int:
    from calibration.runs.replay_duties import (
        MIN_BIN_FRAMES,
        START,
        TOLERANCE_DPS,
        TOLERANCE_FRAC,
        bins_verdict,
        format_bins,
        format_frame_fit,
        frame_fit,
        replay_run,
        run_yaw_deg,
        write_replay,
    )
    from twin.sim.camera_config import CameraConfig
    from twin.sim.chassis_params import model_chassis
    from twin.sim.command_params import command_params
    from twin.sim.room import check_on_floor

    out = args.out or Path("out") / "replay" / Path(args.run_dir).resolve().name
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file, expected a folder")
    start = START if args.start is None else args.start
    check_on_floor(start.x_m, start.y_m, "--start")
    choice, physics = command_params(args.params, args.preset)
    params, physics = choice.params, physics or model_chassis()
    if args.overhead is not None and (args.video_offset is None or not args.overhead.is_file()):
        raise ValueError(f"--overhead {args.overhead}: no such file" if args.video_offset is not None else
                         "--overhead needs --video-offset (the clip's [alignment] log_offset_s)")
    camera = CameraConfig(latency_s=args.latency, pair_lag_s=args.pair_lag)
    replay = replay_run(args.run_dir, physics=physics, perception=params.perception, camera=camera,
                        start=start, seed=args.seed)
    print(f"{args.run_dir}: {len(replay.columns['t_s'])} frames replayed on the twin "
          f"(latency {camera.latency_s:g} s, pair lag {camera.pair_lag_s:g} s, from ({start.x_m:g}, {start.y_m:g}) m, "
          f"{start.yaw_deg:g} deg)")
    print(format_bins(replay.bins))
    print(f"within: the twin's true median within {100 * TOLERANCE_FRAC:g} % (or {TOLERANCE_DPS:g} deg/s) of the "
          f"real car's, judged where the run has >= {MIN_BIN_FRAMES} frames with a rate")
    print(bins_verdict(replay.bins))
    print(format_frame_fit(frame_fit(replay.columns), run_yaw_deg(replay)))
    if args.overhead is not None:
        _print_against_video(args, replay)
    bumped = int(replay.columns["twin_bumped"].sum())
    if bumped:
        print(f"warning: the twin's follower touched the room in {bumped} frames; try another --start")
    for path in write_replay(replay, out):
        print(f"wrote {path}")
    return 0


def _print_against_video(args: argparse.Namespace, replay) -> None:
    """The replayed follower against the overhead video's: position after the best rigid move, turn over the run."""
    import numpy as np

    from calibration.overhead import tracks as overhead

    cols = replay.columns
    check = overhead.turn_against_video(overhead.read_table(args.overhead, overhead.TRACK_COLUMNS), args.video_offset,
                                        cols["t_s"], np.column_stack([cols["twin_x_m"], cols["twin_y_m"]]),
                                        cols["twin_yaw_deg"])
    (a0, a1), (b0, b1) = check.windows_s
    print(f"overhead video: the replayed follower {100 * check.fit.rms_m:.1f} cm RMS off the video's after the best "
          f"rigid move ({check.fit.frames} video frames); turn from log {a0:.2f}-{a1:.2f} s to {b0:.2f}-{b1:.2f} s "
          f"(directions of travel): twin {check.path_turn_deg:+.1f} deg, video {check.video_turn_deg:+.1f}")


def _make_scenario(args: argparse.Namespace) -> int:
    from calibration.runs.scenario_make import make_scenario
    from twin.scenario.scenario_files import SCENARIO_DIR, user_scenario_dir, write_scenario

    if not re.fullmatch(r"[a-z0-9][a-z0-9_-]*", args.name):
        raise ValueError(f"--name {args.name!r}: expected lower-case letters, digits, '-' and '_' (a file name)")
    if args.out is not None and not args.out.is_dir():
        raise ValueError(f"--out {args.out}: no such folder")
    out = args.out or user_scenario_dir()
    from twin.scenario.catalog import INVENTED, SCENARIOS

    if args.name in INVENTED or (args.name in SCENARIOS and not (out / f"{args.name}.toml").is_file()):
        raise ValueError(f"--name {args.name!r}: a scenario of that name exists already "
                         + ("(an invented one)" if args.name in INVENTED else
                            f"(in {SCENARIO_DIR} or {user_scenario_dir()})")
                         + "; two scenarios of one name would break every command that lists them")
    scenario = make_scenario(args.source, args.name, args.description)
    out.mkdir(parents=True, exist_ok=True)
    path = write_scenario(scenario, out, f"Written by `twin make-scenario {args.source} --name {args.name}` "
                                         "(calibration/runs/scenario_make.py): regenerate it, do not edit it.")
    print(f"{scenario.name}: {scenario.duration_s:.2f} s, "
          + (f"truck path of {len(scenario.leader_path.t_s)} rows" if scenario.leader_path is not None
             else f"{len(scenario.segments)} segment(s)")
          + f", {len(scenario.sheet_raised_s)} sheet span(s); wrote {path}")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``replay-duties``, ``reenact`` and ``make-scenario`` (importing nothing heavy: ``twin --help`` reads it)."""
    rep = subparsers.add_parser("replay-duties", help="a run's logged duties on the twin, open loop: yaw rate "
                                                      "from both cameras' frames, per frame and by duty pair")
    rep.add_argument("run_dir", type=Path, help="run folder: telemetry.csv (2019 or this project's) and frames.npz")
    rep.add_argument("--out", type=Path, help="output folder (default out/replay/RUN_NAME)")
    rep.add_argument("--preset", help="controller preset the params start from (default paper)")
    rep.add_argument("--params", type=Path, help="params file on top of its own preset line, else of --preset: its "
                                                 "[twin] table sets the car's physics, its [perception] the camera's "
                                                 "field of view (Eq. 13)")
    rep.add_argument("--latency", type=float, default=0.1, help="logged frame to motors, s (default 0.1)")
    rep.add_argument("--overhead", type=Path, help="the run's overhead_track.csv (twin overhead-track): compare the "
                                                   "replayed follower with the video's")
    rep.add_argument("--video-offset", type=float, help="video time minus log time, s (the clip's log_offset_s)")
    rep.add_argument("--pair-lag", type=float, default=0.0,
                     help="frames delivered in pairs: the second of a pair is this much older at its logged time, s "
                          "(twin.sim.camera_config.CameraConfig.pair_lag_s; the 2019 frames fit 0.05; default 0)")
    rep.add_argument("--start", type=_start,
                     help="X,Y,YAW_DEG where the twin's follower starts (default: the room's south-west, facing "
                          "north-east, calibration.runs.replay_duties.START)")
    rep.add_argument("--seed", type=_seed, default=0, help=f"seed of the twin camera's noise, 0-{MAX_SEED} (default 0)")
    rep.set_defaults(handler=_replay_duties)

    cmd = subparsers.add_parser("reenact", help="a recorded run in closed loop along its truck's path, "
                                                "compared with its log frame by frame")
    cmd.add_argument("run_dir", type=Path, help="run folder: the 2019 car's, `follower-car run`'s or `twin run`'s")
    cmd.add_argument("--out", type=Path, help="output folder (default out/reenact/RUN_NAME)")
    cmd.add_argument("--preset", help="controller preset (default: the run's params.toml, else flown2019)")
    cmd.add_argument("--params", help="params file on top of its own preset line, else of --preset, else of "
                                      "flown2019; its [twin] table sets the physics (default: the model's)")
    cmd.add_argument("--seed", type=_seed, help=f"seed of the sensor noise, 0-{MAX_SEED} (default: the run's own, "
                                                 "else 0)")
    cmd.add_argument("--leader-path", help="leader_path.csv to move the truck along instead of rebuilding it")
    cmd.add_argument("--range-scale", type=float, help="multiply the logged range by this to place the ball "
                                                        "(default: measured on the run's frames, "
                                                        "calibration/runs/ball_disc.py)")
    cmd.add_argument("--video", action="store_true", help="also write reenact.mp4 (real | twin | mask | logs)")
    cmd.add_argument("--sheet-speed", type=_sheet_speed, default="auto",
                     help="the sheet's edge across the line of sight: auto (fitted to the mask areas next to the "
                          "blind spans, calibration/runs/sheet_fit.py; a twin-made run's own), instant, or m/s")
    cmd.add_argument("--pair-lag", type=float, help="frames delivered in pairs: the second of a pair is this much "
                                                     "older than its logged time, s (CameraConfig.pair_lag_s; the "
                                                     "2019 frames fit 0.03-0.05 open loop; default: the run's own, "
                                                     "0 for a 2019 log)")
    cmd.add_argument("--seeds", type=_seed_runs, help="instead: N closed-loop runs with the filter on and N with it "
                                                      f"off (N at most {MAX_SEED_RUNS}), on the camera's own clock; "
                                                      "claims.csv and claims.md")
    cmd.add_argument("--quiet", action="store_true", help="no progress bar")
    add_controller_option(cmd)
    cmd.set_defaults(handler=_reenact)

    make = subparsers.add_parser("make-scenario", help="a scenario data file from a recorded run folder (its "
                                                       "truck path, start, sheet) or an overhead circle's TOML")
    make.add_argument("source", type=Path, help="run folder, or an overhead calibration .toml with [circle.truck]")
    make.add_argument("--name", required=True, help="the scenario's name (`twin run NAME`)")
    make.add_argument("--description", help="one line for `twin list`")
    make.add_argument("--out", type=Path, help="folder of NAME.toml (default: your scenarios' folder, "
                                               "$XDG_DATA_HOME/follower-twin/scenarios or ~/.local/share/follower-twin/"
                                               "scenarios, which every command reads; `twin run PATH.toml` runs "
                                               "a file anywhere)")
    make.set_defaults(handler=_make_scenario)
