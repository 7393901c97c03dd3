"""The ``follower-car`` command: run the controller on the car, or dry-run it on a PC.

    follower-car run [--params FILE] [--preset NAME] [--no-kalman] [--log DIR] [--save-frames]
                     [--source picamera2|usb[:N]|RUN_DIR] [--pace fast|recorded] [--dry-run] [--wait]
    follower-car recover DIR

``--dry-run`` drives gpiozero's mock pins instead of the Pi's (nothing moves, a long
press of shutdown only prints its command); a recorded run folder as ``--source`` is only
played in a dry run. ``--log`` may hold ``strftime`` fields (``runs/%Y%m%d-%H%M%S``);
each start of the controller writes a new run folder there. ``recover`` assembles
``frames.npz`` in a run folder left by a crash.
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

from controller.car.camera import PACES, is_recorded_run, open_source
from controller.car.config import CarParams, choose_checked
from controller.car.deps import MissingDependency
from controller.car.drive import L293DDrive
from controller.car.gpio import dry_run_pin_factory, hardware_pin_factory
from controller.car.loop import Car
from controller.car.panel import Panel
from controller.car.recorder import assemble_frames
from controller.car.safety import SafetyGuard
from controller.follower import Follower
from controller.params import Params

log = logging.getLogger("controller.car")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="follower-car", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run the controller: camera -> Follower -> motors")
    run.add_argument("--params", help="TOML params file on top of its own preset line, else of --preset "
                                      "(as in every command); its [car] table sets pins, camera and timings")
    run.add_argument("--preset", default="flown2019", help="parameter preset (paper, flown2019); default flown2019")
    run.add_argument("--no-kalman", action="store_true", help="steer from the raw measurement")
    run.add_argument("--log", metavar="DIR", help="write each drive's telemetry.csv into DIR (strftime fields allowed)")
    run.add_argument("--save-frames", action="store_true", help="also write DIR/frames.npz for controller.replay")
    run.add_argument("--source", default="picamera2",
                     help="picamera2 (default), usb or usb:N (OpenCV device N), or a recorded run folder")
    run.add_argument("--pace", choices=PACES, default="fast",
                     help="a recorded run: as fast as the loop takes frames (default) or at the logged times")
    run.add_argument("--dry-run", action="store_true", help="mock pins: nothing is wired, nothing moves")
    run.add_argument("--wait", action="store_true",
                     help="start each drive on a press of start/stop (the service does this)")
    recover = sub.add_parser("recover", help="assemble frames.npz in a run folder left by a crash")
    recover.add_argument("run_dir")
    return ap


def shutdown_action(command: Sequence[str], *, dry_run: bool, timeout_s: float) -> Callable[[], None]:
    """What a long press of shutdown does: run ``command`` (killed after ``timeout_s``), or in a dry run print it."""
    def run_it() -> None:
        if dry_run:
            print(f"dry run: would run {shlex.join(command)}", flush=True)
            return
        log.info("running %s", shlex.join(command))
        try:
            done = subprocess.run(list(command), check=False, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            log.error("%s did not end within %g s; killed", shlex.join(command), timeout_s)
            return
        except OSError as err:
            log.error("cannot run %s: %s", shlex.join(command), err.strerror or err)
            return
        if done.returncode:
            log.error("%s exited with status %d", shlex.join(command), done.returncode)
    return run_it


def _config(args: argparse.Namespace) -> tuple[Params, CarParams]:
    """The controller's params (``controller.params_choice``) and the ``[car]`` table of the options."""
    choice, car_params = choose_checked(args.params, args.preset)
    return choice.params, car_params


def _run(args: argparse.Namespace) -> int:
    params, car_params = _config(args)
    if args.save_frames and not args.log:
        raise ValueError("--save-frames needs --log DIR")
    if is_recorded_run(args.source) and not args.dry_run:
        raise ValueError("a recorded run folder as --source is only played with --dry-run")
    with contextlib.ExitStack() as stack:
        pin_factory = dry_run_pin_factory() if args.dry_run else hardware_pin_factory()
        drive = L293DDrive.from_params(car_params, pin_factory=pin_factory)
        stack.callback(drive.close)
        panel = Panel.from_params(car_params, pin_factory=pin_factory)
        stack.callback(panel.close)
        source = open_source(args.source, car_params, pace=args.pace)
        stack.callback(source.close)
        kalman = False if args.no_kalman else None
        log.info("source %s, filter %s, %s", args.source,
                 "on" if params.tracker.enabled and not args.no_kalman else "off",
                 "dry run (mock pins)" if args.dry_run else "driving the motors")
        car = Car(source, SafetyGuard(drive, panel), lambda: Follower(params, kalman=kalman),
                  watchdog_s=car_params.watchdog_s, log_dir=args.log, save_frames=args.save_frames,
                  wait_for_start=args.wait,
                  shutdown=shutdown_action(car_params.shutdown_command, dry_run=args.dry_run,
                                                  timeout_s=car_params.shutdown_timeout_s))
        return car.run()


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
