"""Tune the steering law's gains (Eq. 21) on the twin over the 2019 scenarios, with domain randomisation.

    python examples/tune_gains.py --out tuned.toml [--budget 40] [--tune-seeds 3] [--test-seeds 10]

scipy.optimize's Nelder-Mead moves alpha_s (``steer_gain``) and alpha_r (``throttle_gain_per_m``) of the
flown2019 preset, in log space, to lower the mean over the scenarios and the tuning seeds of: the fraction
of the run without the ball plus the RMS true range error over r_d. Each seed draws its own room light and
camera latency (``RANDOMIZE``, a sweep spec's ``[randomize]`` table). The seeds used for the report are not
those used for tuning; the report gives, with a 95 % t-interval over them, how many more seconds the tuned
car sees the truck and how much nearer it holds r_d than flown2019. The tuned file is checked as
``follower-car run --params`` checks it (its ``[car]`` table and every bound), so it could be flown.
"""
from __future__ import annotations

from twin.sim.gl import choose_backend

choose_backend()  # a program: the OpenGL backend before MuJoCo loads

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Optional, Sequence  # noqa: E402

import numpy as np  # noqa: E402
from scipy import optimize, stats  # noqa: E402

from controller.car.config import choose_checked  # noqa: E402
from controller.params import Params, preset, save_params  # noqa: E402
from twin.run import run  # noqa: E402
from twin.sweep.run_axes import run_config  # noqa: E402
from twin.sweep.spec import Randomizer  # noqa: E402

SCENARIOS = ("left-turn-2019", "sporadic-obscuration-2019", "circle-2019")
RANDOMIZE = {"seed": 22, "scene.light_level": [0.7, 1.3], "camera.latency_s": [0.05, 0.15]}
TEST_SEED_OFFSET = 1000
"""The report's seeds start here: none of them tunes."""


def outcome(gains: tuple[float, float], scenario: str, seed: int, duration_s: Optional[float]) -> tuple[float, float]:
    """(seconds with the ball in view, RMS range error m) of one randomised run with ``gains``."""
    cell = {"scenario": scenario, "preset": "flown2019", "seed": seed, "params.steering.steer_gain": gains[0],
            "params.steering.throttle_gain_per_m": gains[1]}
    if duration_s is not None:
        cell["duration_s"] = duration_s
    summary = run(run_config(Randomizer.parse(RANDOMIZE).draw(cell))).summary
    return summary["visible_fraction"] * summary["duration_s"], summary["rms_range_error_m"]


def cost(log_gains: np.ndarray, scenarios: Sequence[str], seeds: Sequence[int], duration_s: Optional[float]) -> float:
    gains = tuple(float(g) for g in np.exp(log_gains))
    r_d = preset("flown2019").steering.desired_range_m
    total = 0.0
    for scenario in scenarios:
        for seed in seeds:
            try:
                seen_s, rms_m = outcome(gains, scenario, seed, duration_s)
            except ValueError:  # a gain out of its bounds (controller.params)
                return math.inf
            length_s = duration_s or run_config({"scenario": scenario}).run_duration_s
            total += (1.0 - seen_s / length_s) + rms_m / r_d
    return total / (len(scenarios) * len(seeds))


def interval(differences: np.ndarray) -> tuple[float, float, float]:
    """Mean and 95 % t-interval of paired differences."""
    mean = float(np.mean(differences))
    if len(differences) < 2:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.975, len(differences) - 1) * stats.sem(differences))
    return mean, mean - half, mean + half


def tuned_params(gains: tuple[float, float]) -> Params:
    base = preset("flown2019")
    return replace(base, steering=replace(base.steering, steer_gain=gains[0], throttle_gain_per_m=gains[1]))


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="the tuned params file")
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--budget", type=int, default=40, help="cost evaluations of the optimiser")
    ap.add_argument("--tune-seeds", type=int, default=3)
    ap.add_argument("--test-seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, help="cap every run at this many simulated seconds")
    args = ap.parse_args(argv)
    steering = preset("flown2019").steering
    start = np.log([steering.steer_gain, steering.throttle_gain_per_m])
    found = optimize.minimize(cost, start, args=(args.scenarios, range(args.tune_seeds), args.duration),
                              method="Nelder-Mead", options={"maxfev": args.budget, "xatol": 0.02, "fatol": 1e-3})
    gains = tuple(float(g) for g in np.exp(found.x))
    params = tuned_params(gains)
    save_params(params, args.out)
    choose_checked(args.out, None)  # what follower-car run --params would refuse, refused here
    seen, nearer = [], []
    for scenario in args.scenarios:
        for seed in range(TEST_SEED_OFFSET, TEST_SEED_OFFSET + args.test_seeds):
            tuned = outcome(gains, scenario, seed, args.duration)
            flown = outcome((steering.steer_gain, steering.throttle_gain_per_m), scenario, seed, args.duration)
            seen.append(tuned[0] - flown[0])
            nearer.append(flown[1] - tuned[1])
    print(f"tuned alpha_s {gains[0]:.2f} (flown2019 {steering.steer_gain:g}), alpha_r {gains[1]:.2f} "
          f"({steering.throttle_gain_per_m:g}) after {found.nfev} evaluations; wrote {args.out}")
    for label, values, unit in (("longer in view", seen, "s"), ("nearer r_d (RMS)", nearer, "m")):
        mean, low, high = interval(np.array(values))
        print(f"{label}: {mean:+.3f} {unit}, 95 % interval [{low:+.3f}, {high:+.3f}] over {len(values)} "
              f"held-out runs ({args.test_seeds} seeds x {len(args.scenarios)} scenarios)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
