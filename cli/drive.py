"""``twin drive``: the twin's follower at fixed duties, open loop (Section III's stopwatch tests).

    twin drive --duty-left 0.8 --duty-right 1.0 --duration 4 [--params my_car.toml]

Prints the steady forward speed, yaw rate and turn radius that ``twin.sim.fixed_duty_motion.measure_motion``
measures, and the supply's volts and current. Imports no MuJoCo at its top (``twin --help`` reads it).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from twin.sim.pose import ORIGIN, Pose2D

if TYPE_CHECKING:
    from twin.sim.fixed_duty_motion import Motion

DRIVE_STARTS = (Pose2D(-2.4, -1.0, 0.0), ORIGIN)
"""Where ``twin drive`` starts: west, with 5.2 m of free floor ahead between the shelf and the
armchair (straight runs); if the car runs into the room from there (spins and turns drift into
the shelf), at the room's middle, with 1.8 m free on every side."""
MIN_DRIVE_S = 1.0
"""Shorter, and the window after the settle is start-up, not steady motion."""
MAX_DRIVE_S = 10.0
"""Top speed (0.52 m/s) for this long still stops short of the east wall."""


def _drive(args: argparse.Namespace) -> int:
    from twin.sim.chassis_params import model_chassis
    from twin.sim.command_params import command_params
    from twin.sim.fixed_duty_motion import SETTLE_S, measure_motion
    from twin.sim.physics import TwinPhysics
    from twin.sim.world import WorldOptions

    for name in ("duty_left", "duty_right"):
        value = getattr(args, name)
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"--{name.replace('_', '-')}: a duty must be in [0, 1], got {value!r}")
    if not MIN_DRIVE_S <= args.duration <= MAX_DRIVE_S:
        raise ValueError(f"--duration: must be in [{MIN_DRIVE_S:g}, {MAX_DRIVE_S:g}] s, got {args.duration!r}")
    physics = command_params(args.params, None)[1] or model_chassis()
    twin = TwinPhysics.from_world(WorldOptions(chassis=physics))
    settle_s = min(SETTLE_S, args.duration / 2)
    for start in DRIVE_STARTS:
        motion = measure_motion(twin, args.duty_left, args.duty_right, settle_s=settle_s,
                                measure_s=args.duration - settle_s, start=start)
        if not motion.bumped:
            break
    else:
        raise ValueError(f"the car ran into the room within {args.duration:g} s at these duties "
                         "from every start; drive for a shorter --duration")
    state = twin.drive_state()
    print(f"duty left {args.duty_left:g}, right {args.duty_right:g}, from rest at ({start.x_m:g}, {start.y_m:g}) m; "
          f"steady over the last {args.duration - settle_s:g} of {args.duration:g} s:")
    print(f"  forward speed  {motion.speed_mps:.3f} m/s")
    print(f"  yaw rate       {motion.yaw_rate_dps:+.1f} deg/s (counter-clockwise +)")
    print(f"  turn radius    {_turn_text(motion)}")
    print(f"  motor supply   {state.bus_v:.2f} V out of the L293D, {state.battery_a:.2f} A from the battery")
    return 0


def _turn_text(motion: Motion) -> str:
    """The turn radius in words: none when the car stands still, ``straight`` when it does not turn."""
    from twin.sim.fixed_duty_motion import STILL_DPS, STILL_MPS

    if motion.speed_mps < STILL_MPS and abs(motion.yaw_rate_dps) < STILL_DPS:
        return "none: the car does not move"
    radius = motion.turn_radius_m
    return "straight" if math.isinf(radius) else f"{abs(radius):.3f} m to the {'left' if radius > 0 else 'right'}"


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``drive`` to the ``twin`` subparsers."""
    drive = subparsers.add_parser("drive", help="open-loop drive at fixed duties: speed, yaw rate, turn radius")
    drive.add_argument("--duty-left", type=float, required=True, help="PWM duty of the left wheels, 0-1")
    drive.add_argument("--duty-right", type=float, required=True, help="PWM duty of the right wheels, 0-1")
    drive.add_argument("--duration", type=float, default=3.5,
                       help=f"simulated seconds from rest (default 3.5, at most {MAX_DRIVE_S:g}); "
                            "the car settles first (twin.sim.fixed_duty_motion.SETTLE_S, at most half of it), "
                            "then is measured")
    drive.add_argument("--params", type=Path, help="params file whose [twin] table sets the car's physics")
    drive.set_defaults(handler=_drive)
