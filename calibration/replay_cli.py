"""``twin replay-duties RUN_DIR``: a run's duties on the twin, open loop; both cameras' yaw rates compared.

    twin replay-duties data/real_runs/leftTurnKalman --out out/replay_ltk [--params my_car.toml]

Writes ``replay.csv``, ``by_duty.csv`` and ``replay.png`` (``calibration.replay_duties``) and prints the
table by duty pair. Bad input raises ``ValueError``, which ``twin`` turns into one line and exit code 2.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from twin.pose import Pose2D


def _start(text: str) -> Pose2D:
    try:
        x_m, y_m, yaw_deg = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,YAW_DEG (m, m, deg), got {text!r}") from None
    if not all(math.isfinite(v) for v in (x_m, y_m, yaw_deg)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return Pose2D(x_m, y_m, yaw_deg)


def _replay_duties(args: argparse.Namespace) -> int:
    from calibration.replay_duties import (MIN_BIN_FRAMES, START, TOLERANCE_DPS, TOLERANCE_FRAC, bins_verdict,
                                           format_bins, replay_run, write_replay)
    from twin.camera_config import CameraConfig
    from twin.command_params import command_params
    from twin.chassis_params import model_chassis

    choice, physics = command_params(args.params, args.preset)
    params, physics = choice.params, physics or model_chassis()
    camera = CameraConfig(latency_s=args.latency)
    start = START if args.start is None else args.start
    replay = replay_run(args.run_dir, physics=physics, perception=params.perception, camera=camera,
                        start=start, seed=args.seed)
    print(f"{args.run_dir}: {len(replay.columns['t_s'])} frames replayed on the twin "
          f"(latency {camera.latency_s:g} s, from ({start.x_m:g}, {start.y_m:g}) m, {start.yaw_deg:g} deg)")
    print(format_bins(replay.bins))
    print(f"within: the twin's true median within {100 * TOLERANCE_FRAC:g} % (or {TOLERANCE_DPS:g} deg/s) of the "
          f"real car's, judged where the run has >= {MIN_BIN_FRAMES} frames with a rate")
    print(bins_verdict(replay.bins))
    bumped = int(replay.columns["twin_bumped"].sum())
    if bumped:
        print(f"warning: the twin's follower touched the room in {bumped} frames; try another --start")
    for path in write_replay(replay, args.out or Path("out") / "replay" / Path(args.run_dir).resolve().name):
        print(f"wrote {path}")
    return 0


def add_replay_duties(subparsers: argparse._SubParsersAction) -> None:
    """Add ``replay-duties`` to the ``twin`` subparsers (importing nothing heavy: ``twin --help`` reads it)."""
    rep = subparsers.add_parser("replay-duties", help="a run's logged duties on the twin, open loop: yaw rate "
                                                      "from both cameras' frames, per frame and by duty pair")
    rep.add_argument("run_dir", type=Path, help="run folder: telemetry.csv (2019 or this project's) and frames.npz")
    rep.add_argument("--out", type=Path, help="output folder (default out/replay/RUN_NAME)")
    rep.add_argument("--preset", help="controller preset the params start from (default paper)")
    rep.add_argument("--params", type=Path, help="params file on top of its own preset line, else of --preset: its "
                                                 "[twin] table sets the car's physics, its [perception] the camera's "
                                                 "field of view (Eq. 13)")
    rep.add_argument("--latency", type=float, default=0.1, help="logged frame to motors, s (default 0.1)")
    rep.add_argument("--start", type=_start,
                     help="X,Y,YAW_DEG where the twin's follower starts (default: the room's south-west, facing "
                          "north-east, calibration.replay_duties.START)")
    rep.add_argument("--seed", type=int, default=0, help="seed of the twin camera's noise (default 0)")
    rep.set_defaults(handler=_replay_duties)
