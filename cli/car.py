"""The ``follower-car`` command: run the controller on the car, or dry-run it on a PC.

    follower-car run [--params FILE] [--preset NAME] [--no-kalman] [--controller SPEC] [--log DIR] [--save-frames]
                     [--source picamera2|usb[:N]|RUN_DIR] [--pace fast|recorded] [--dry-run] [--wait]
    follower-car recover DIR

``--dry-run`` drives gpiozero's mock pins instead of the Pi's (nothing moves, a long
press of shutdown only prints its command); a recorded run folder as ``--source`` is only
played in a dry run. ``--log`` may hold ``strftime`` fields (``runs/%Y%m%d-%H%M%S``);
each start of the controller writes a new run folder there. ``recover`` assembles
``frames.npz`` in a run folder left by a crash. Imports the controller's dependencies only (it runs on the Pi).
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Optional, Sequence

from cli.controller_option import add_controller_option
from controller.car.camera import PACES
from controller.car.config import choose_checked
from controller.car.deps import MissingDependency
from controller.car.launch import log, run_car
from controller.car.recorder import assemble_frames


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="follower-car", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run the controller: camera -> Follower -> motors",
                         epilog="exit status 0 when the drives ended as asked (the end of a recorded run, a button, "
                                "a signal), exit status 1 when a safe stop ended the run (its one ERROR line says "
                                "why: the motors are off), exit status 2 for bad options or input")
    run.add_argument("--params", help="TOML params file on top of its own preset line, else of --preset "
                                      "(as in every command); its [car] table sets pins, camera and timings")
    run.add_argument("--preset", default="flown2019", help="parameter preset (paper, flown2019); default flown2019")
    run.add_argument("--no-kalman", action="store_true", help="steer from the raw measurement")
    run.add_argument("--log", metavar="DIR", help="write each drive's telemetry.csv into DIR (strftime fields allowed)")
    run.add_argument("--save-frames", action="store_true", help="also write DIR/frames.npz for follower-replay")
    run.add_argument("--source", default="picamera2",
                     help="picamera2 (default), usb or usb:N (OpenCV device N), or a recorded run folder")
    run.add_argument("--pace", choices=PACES, default="fast",
                     help="a recorded run: as fast as the loop takes frames (default) or at the logged times")
    run.add_argument("--dry-run", action="store_true", help="mock pins: nothing is wired, nothing moves")
    run.add_argument("--wait", action="store_true",
                     help="start each drive on a press of start/stop (the service does this)")
    add_controller_option(run)
    recover = sub.add_parser("recover", help="assemble frames.npz in a run folder left by a crash")
    recover.add_argument("run_dir")
    return ap


def _run(args: argparse.Namespace) -> int:
    """The controller's params (``controller.params_choice``) and the ``[car]`` table of the options, then the drive."""
    choice, car_params = choose_checked(args.params, args.preset)
    return run_car(choice.params, car_params, source=args.source, pace=args.pace, dry_run=args.dry_run,
                   no_kalman=args.no_kalman, log_dir=args.log, save_frames=args.save_frames, wait=args.wait,
                   controller=args.controller)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        if args.command == "recover":
            n = assemble_frames(Path(args.run_dir))
            print(f"{args.run_dir}: frames.npz with {n} frames")
            return 0
        return _run(args)
    except (ValueError, MissingDependency, RuntimeError, OSError) as err:
        log.error("follower-car: %s", err)
        return 2


if __name__ == "__main__":
    sys.exit(main())
