"""The bounds of every count a command or a file takes, in one home: a run's seed and duration, a sweep's
cells, the seeds ``twin reenact --seeds`` runs.

Plain Python (no numpy, no MuJoCo), so that ``twin --help`` states them and every reader checks them alike.
"""
from __future__ import annotations

from typing import Any

from controller.tomlfile import brief

MAX_SEED = 2 ** 32 - 1
"""Seeds are 0 to 2^32 - 1: numpy's generators take them, and a results table's int64 column and Parquet hold them."""
MAX_DURATION_S = 3600.0
"""Longest run: an hour of simulated time (about 54,000 frames at 15 Hz)."""
MAX_CELLS = 100_000
"""Most cells (runs) of one sweep (``sweeps/fig5_claims.toml`` makes 250); a spec that makes more is refused
before a cell is built."""
MAX_SEED_RUNS = 1000
"""Most seeds of ``twin reenact --seeds`` (each one closed-loop run with the filter on and one with it off)."""
MAX_OVERHEAD_FACTOR = 20
"""Most overhead frames a video renders per camera frame (``--overhead-factor``): 300 frames a second at 15 Hz."""
CONNECT_TIMEOUT_S = 5.0
"""How long ``twin sweep --address HOST:PORT`` may take to take a connection before the address counts as dead."""


def check_seed(seed: Any, name: str = "seed") -> int:
    """``seed`` if it is a whole number in [0, ``MAX_SEED``], else ``ValueError`` naming ``name``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{name}: expected a whole number in 0-{MAX_SEED}, got {brief(seed)}")
    return seed


def check_duration_s(duration_s: Any, name: str = "duration_s") -> float:
    """``duration_s`` if it is a finite time in (0, ``MAX_DURATION_S``], else ``ValueError`` naming ``name``."""
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) \
            or not 0 < duration_s <= MAX_DURATION_S:
        raise ValueError(f"{name}: must be in (0, {MAX_DURATION_S:g}] s, got {brief(duration_s)}")
    return float(duration_s)
