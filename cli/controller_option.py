"""``--controller SPEC``, the same option for ``twin run``, ``twin reenact`` and ``follower-car run``.

It imports only argparse, so ``twin --help`` and the car's command stay light; the handler resolves the
spec with ``controller.loader`` (a spec that cannot be built is one line and exit code 2).
"""
from __future__ import annotations

import argparse

CONTROLLER_HELP = ("your controller instead of the built-in Follower: module:factory or path/to/file.py:factory "
                   "(factory(params) or factory() returns an object with step(frame, t_s) -> Command and reset(); "
                   "see examples/)")


def add_controller_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--controller", metavar="SPEC", help=CONTROLLER_HELP)
