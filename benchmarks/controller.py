"""Microseconds per frame of ``detect`` and a whole ``Follower`` step, beside the plain Eq. 9-12.

    python -m benchmarks.controller [--repeat N]

Runs on the PC and on the Pi alike (numpy and filterpy only). The frames are
synthetic: a noisy floor and a ball covering 0.59 % of the image (1 m away).
"""
from __future__ import annotations

import argparse
import math
import statistics
import time
from typing import Callable, Optional, Sequence

import numpy as np

from benchmarks.table import publish
from controller.follower import Follower
from controller.frame_size import FRAME_HEIGHT_PX, FRAME_WIDTH_PX
from controller.params import preset
from controller.perception import detect
from controller.reference import plain_area_pct, plain_mask

SIZES = tuple((k * FRAME_WIDTH_PX, k * FRAME_HEIGHT_PX) for k in (1, 2, 4, 8))
"""The car's frame (80x60) and 2, 4 and 8 times it."""


def synthetic_frame(width: int, height: int, seed: int = 0) -> np.ndarray:
    """A floor of grey noise with a yellow ball covering 0.59 % of the frame, right of centre."""
    rng = np.random.default_rng(seed)
    frame = rng.integers(55, 90, (height, width, 3), dtype=np.uint8)
    radius = math.sqrt(0.0059 * width * height / math.pi)
    yy, xx = np.mgrid[0:height, 0:width]
    ball = (xx - 0.6 * width) ** 2 + (yy - 0.5 * height) ** 2 <= radius ** 2
    frame[ball] = (135, 160, 13)
    return frame


def per_call_us(fn: Callable[[], object], repeat: int) -> float:
    """Median over ``repeat`` batches of the time per call, in microseconds."""
    fn()
    batch = 1
    while True:  # batches of at least 20 ms
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        if time.perf_counter() - t0 >= 0.02:
            break
        batch *= 2
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        samples.append((time.perf_counter() - t0) / batch * 1e6)
    return statistics.median(samples)


def plain_pipeline(frame: np.ndarray) -> float:
    """Eq. 9-12 in plain float64 numpy, plus Eq. 13-14, for the baseline."""
    p = preset("paper").perception
    visible, mask = plain_mask(frame, p)
    area_pct = plain_area_pct(mask)
    return p.range_const_m / math.sqrt(area_pct) if visible and area_pct > 0 else 0.0


def run(repeat: int = 7) -> list[dict[str, float]]:
    """One row per frame size: plain, detect and Follower step times and the speed-up."""
    rows = []
    params = preset("paper")
    for width, height in SIZES:
        frame = synthetic_frame(width, height)
        follower = Follower(params)
        clock = iter(range(10 ** 9))
        plain = per_call_us(lambda: plain_pipeline(frame), repeat)
        fast = per_call_us(lambda: detect(frame, params), repeat)
        step = per_call_us(lambda: follower.step(frame, next(clock) * 0.1), repeat)
        rows.append({"width": width, "height": height, "plain_us": plain, "detect_us": fast,
                     "step_us": step, "speedup": plain / fast})
    return rows


def format_table(rows: Sequence[dict[str, float]]) -> str:
    head = f"{'frame':>9} {'plain Eq.9-12 us':>17} {'detect us':>10} {'speed-up':>9} {'Follower.step us':>17}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['width']:>4}x{r['height']:<4} {r['plain_us']:>17.1f} {r['detect_us']:>10.1f} "
                     f"{r['speedup']:>8.1f}x {r['step_us']:>17.1f}")
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.controller", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="batches per measurement (median taken)")
    args = ap.parse_args(argv)
    publish("controller", f"controller: microseconds per frame (goal: detect >= 2x plain at "
                          f"{FRAME_WIDTH_PX}x{FRAME_HEIGHT_PX}, >= 8x at 4 times that)\n"
                          + format_table(run(args.repeat)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
