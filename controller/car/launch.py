"""The car's controller session: camera -> Follower -> motors until stopped, and what shutdown runs.

``run_car`` opens the pins (the Pi's, or gpiozero's mock ones in a dry run: nothing moves), the
camera or a recorded run folder (played only in a dry run), and runs ``controller.car.loop.Car``;
``follower-car`` (``cli.car``) parses the options.
"""
from __future__ import annotations

import contextlib
import logging
import shlex
import subprocess
from typing import Callable, Optional, Sequence

from controller.car.camera import is_recorded_run, open_source
from controller.car.config import CarParams
from controller.car.drive import L293DDrive
from controller.car.gpio import dry_run_pin_factory, hardware_pin_factory
from controller.car.loop import Car
from controller.car.panel import Panel
from controller.car.safety import SafetyGuard
from controller.follower import Follower
from controller.interface import Controller
from controller.loader import BUILT_IN, build, load
from controller.params import Params

log = logging.getLogger("controller.car")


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


def _controller_maker(text: Optional[str], params: Params) -> tuple[Callable[[], Controller], str]:
    """A new controller for each drive and its name: ``text``'s (built once now, so a bad one stops the
    start with one line), else the built-in ``Follower``."""
    if text is None:
        return (lambda: Follower(params)), BUILT_IN
    first, spec = load(text, params)
    made = [first]
    return (lambda: made.pop() if made else build(spec, params)), spec.spec


def run_car(params: Params, car_params: CarParams, *, source: str, pace: str = "fast", dry_run: bool = False,
            no_kalman: bool = False, log_dir: Optional[str] = None, save_frames: bool = False,
            wait: bool = False, controller: Optional[str] = None) -> int:
    """Drive the car with ``Follower(params)`` (or ``controller``'s, ``controller.loader``) from ``source``
    until stopped, behind ``controller.safety_layer``; returns the exit code.

    Args: ``source`` picamera2, usb[:N] or a recorded run folder (dry run only); ``pace`` of a recorded
    run; ``log_dir`` each drive's run folder (strftime fields allowed); ``wait`` for a press of start/stop.
    """
    if save_frames and not log_dir:
        raise ValueError("--save-frames needs --log DIR")
    if is_recorded_run(source) and not dry_run:
        raise ValueError("a recorded run folder as --source is only played with --dry-run")
    params = params.with_kalman(False) if no_kalman else params
    make, name = _controller_maker(controller, params)
    with contextlib.ExitStack() as stack:
        pin_factory = dry_run_pin_factory() if dry_run else hardware_pin_factory()
        drive = L293DDrive.from_params(car_params, pin_factory=pin_factory)
        stack.callback(drive.close)
        panel = Panel.from_params(car_params, pin_factory=pin_factory)
        stack.callback(panel.close)
        source = open_source(source, car_params, pace=pace)
        stack.callback(source.close)
        log.info("source %s, filter %s, %s", source,
                 "on" if params.tracker.enabled and not no_kalman else "off",
                 "dry run (mock pins)" if dry_run else "driving the motors")
        car = Car(source, SafetyGuard(drive, panel), make, params=params, controller_name=name,
                  watchdog_s=car_params.watchdog_s, log_dir=log_dir, save_frames=save_frames,
                  wait_for_start=wait,
                  shutdown=shutdown_action(car_params.shutdown_command, dry_run=dry_run,
                                                  timeout_s=car_params.shutdown_timeout_s))
        return car.run()
