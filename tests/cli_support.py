"""Helpers of the command tests: one package's commands parsed and run, a number read off their print, a cap on
the memory a command may take."""
import argparse
import contextlib
import resource
from typing import Callable, Iterator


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


def _address_space_bytes() -> int:
    with open("/proc/self/status", encoding="ascii") as status:
        return next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))


@contextlib.contextmanager
def address_space_capped(extra_bytes: int) -> Iterator[None]:
    """This process may grow by ``extra_bytes`` of address space at most: beyond, MemoryError, not swapping."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (_address_space_bytes() + extra_bytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
