"""Helpers of the command tests: one package's commands parsed and run, a number read off their print, a cap on
the memory a command may take."""
import argparse
import contextlib
import csv
import resource
from pathlib import Path
from typing import Callable, Iterator

import numpy as np


def run_command(add_commands: Callable[[argparse._SubParsersAction], None], *argv: str) -> int:
    """Parse ``argv`` with the commands ``add_commands`` adds and run the handler."""
    parser = argparse.ArgumentParser(prog="twin")
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(argv))
    return args.handler(args)


def write_follower_log(path: Path, frames: int, hidden_every: int, column_px: Callable[[int], int]) -> None:
    """A telemetry.csv as ``follower-car run`` writes it: the real Follower (paper preset) at 10 Hz on 80x60
    frames with a 3x3 yellow ball at ``column_px(i)``, hidden on frames ``i % hidden_every == 3``."""
    import numpy as np

    from controller import Follower, preset
    from controller.telemetry import TelemetryWriter

    follower = Follower(preset("paper"))
    with TelemetryWriter(path) as writer:
        for i in range(frames):
            frame = np.zeros((60, 80, 3), np.uint8)
            if i % hidden_every != 3:
                x = column_px(i)
                frame[28:31, x:x + 3] = (255, 255, 0)
            writer.write(follower.step(frame, 0.1 * i).record)


def write_duty_run(folder: Path, t_s: np.ndarray, duty_left: np.ndarray, duty_right: np.ndarray,
                   frames: np.ndarray) -> Path:
    """A run folder of logged duties and camera frames (nothing seen), as `twin run --save-frames` writes one."""
    folder.mkdir()
    with open(folder / "telemetry.csv", "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["t_s", "frame", "visible", "duty_left", "duty_right"])
        writer.writerows([[repr(float(t)), i, 0, repr(float(dl)), repr(float(dr))] for i, (t, dl, dr) in
                          enumerate(zip(t_s, duty_left, duty_right))])
    np.savez(folder / "frames.npz", camera=frames, mask=np.zeros(frames.shape[:3], bool), frame=np.arange(len(t_s)))
    return folder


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
