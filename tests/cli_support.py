"""Helpers of the command tests: one package's commands parsed and run, a number read off their print."""
import argparse
from typing import Callable


def run_command(add_commands: Callable[[argparse._SubParsersAction], None], *argv: str) -> int:
    """Parse ``argv`` with the commands ``add_commands`` adds and run the handler."""
    parser = argparse.ArgumentParser(prog="twin")
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(argv))
    return args.handler(args)


def printed_value(out: str, label: str) -> float:
    """The number after ``label`` on the printed line that starts with it."""
    line = next(line for line in out.splitlines() if line.strip().startswith(label))
    return float(line.split()[len(label.split())])
