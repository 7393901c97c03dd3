"""A sweep spec (TOML) and its cells: tests x grid x random samples x seeds, each with its randomised world.

    seeds = 20                      # 0..19; or [3, 5, 8]; or {start = 100, count = 20}
    preset = "paper"                # any axis here holds for every cell (twin.sweep.run_axes)
    duration_s = 6.0

    [[test]]                        # one or more; a name and its own axes
    name = "left-turn-kalman"
    scenario = "left-turn"
    kalman = true

    [grid]                          # every combination of the lists
    params.steering.desired_range_m = [0.35, 0.45]
    camera.rate_hz = [5.0, 10.0, 15.0]

    [random]                        # samples drawn once, uniform in [min, max] (integers if both are)
    samples = 4
    seed = 1
    camera.latency_s = [0.05, 0.2]

    [randomize]                     # domain randomisation, drawn per seed (the same world for every test)
    seed = 0
    scene.light_level = [0.7, 1.3]
    twin.motor_constant_left_v_s_per_rad = {scale = [0.95, 1.05]}   # a factor on the cell's value

A cell is one run (``twin.sweep.run_axes.run_config``); its key is a hash of all its axes, so a cell is the
same cell in any spec that makes the same run. Errors name the table and the key. Seeds are 0-4294967295 and a
spec makes at most 100000 cells (``twin.sim.limits``), counted before any is built.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Optional

import numpy as np

from controller.loader import resolve
from controller.tomlfile import brief, load_toml
from twin.sim.limits import MAX_CELLS, MAX_SEED, check_seed
from twin.sweep.run_axes import AXIS_DEFAULTS, RUN_AXES, axis_value, check_axis, run_config

TABLES = ("test", "grid", "random", "randomize", "claims")
"""Tables of a spec; every other top-level key is an axis for all cells (``seeds`` aside)."""
META = ("cell", "test", "sample")
"""Columns that say where a cell comes from in its spec, not what it runs."""


@dataclass(frozen=True)
class Cell:
    """One run of a sweep."""

    index: int
    test: str
    sample: int
    axes: dict[str, Any]
    controller_sha256: Optional[str] = None
    """The SHA-256 of the controller's source file: an edited controller makes new cells, never mixed ones."""

    @property
    def key(self) -> str:
        """16 hex digits of the SHA-256 of the axes (and the controller's file hash) as canonical JSON."""
        identity = self.axes if self.controller_sha256 is None else {**self.axes, "": self.controller_sha256}
        text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepSpec:
    name: str
    cells: tuple[Cell, ...]
    swept: tuple[str, ...]
    """The axes that take more than one value (with ``test``): what the aggregates group by."""
    claims: dict[str, Any]
    """The ``[claims]`` table, for ``twin.sweep.claim_check``."""


def _is_value(value: Any) -> bool:
    return not isinstance(value, dict)


def _is_range(value: Any) -> bool:
    """A leaf of ``[randomize]``: ``[min, max]`` or ``{scale = [min, max]}``."""
    return not isinstance(value, dict) or set(value) == {"scale"}


def _flatten(table: Mapping[str, Any], leaf: Callable[[Any], bool] = _is_value) -> dict[str, Any]:
    """Nested TOML tables as dotted names: ``{camera: {rate_hz: 5}}`` -> ``{"camera.rate_hz": 5}``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if leaf(value):
            out[key] = value
        else:
            out.update({f"{key}.{k}": v for k, v in _flatten(value, leaf).items()})
    return out


def _axes(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    axes = _flatten(table)
    for name in axes:
        try:
            check_axis(name)
        except ValueError as err:
            raise ValueError(f"{where}{err}") from None
    return axes


def _whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _count(value: Any, where: str) -> int:
    """A count of ``where`` in 1-``MAX_CELLS`` (every count of a spec makes cells), else ``ValueError``."""
    if not _whole(value) or not 1 <= value <= MAX_CELLS:
        raise ValueError(f"{where}: expected a whole number in 1-{MAX_CELLS}, got {brief(value)}")
    return value


def _seeds(value: Any) -> list[int] | range:
    """``seeds = N`` (0 to N-1), ``[a, b, ...]`` or ``{start, count}``: each seed in 0-``MAX_SEED``, none twice,
    at most ``MAX_CELLS``; checked without building them."""
    if isinstance(value, dict) and set(value) == {"start", "count"}:
        start, count = check_seed(value["start"], "seeds.start"), _count(value["count"], "seeds.count")
        check_seed(start + count - 1, "seeds: start + count - 1")
        return range(start, start + count)
    if _whole(value):
        return range(_count(value, "seeds"))
    if not isinstance(value, list) or not value:
        raise ValueError(f"seeds: expected a count in 1-{MAX_CELLS}, a list of seeds in 0-{MAX_SEED} or "
                         f"{{start, count}}, got {brief(value)}")
    _count(len(value), "seeds: the list's length")
    listed: set[int] = set()
    for i, seed in enumerate(value):
        if check_seed(seed, f"seeds[{i}]") in listed:
            raise ValueError(f"seeds: seed {seed} is listed twice")
        listed.add(seed)
    return value


def _range(where: str, value: Any) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise ValueError(f"{where}: expected [min, max], got {brief(value)}")
    try:
        finite = all(math.isfinite(float(v)) for v in value) and math.isfinite(float(value[1]) - float(value[0]))
    except OverflowError:
        finite = False
    if not finite or all(_whole(v) for v in value) and not -2 ** 62 <= value[0] <= value[1] <= 2 ** 62:
        raise ValueError(f"{where}: expected finite [min, max] (integers within +-2^62), got {brief(value)}")
    if value[0] > value[1]:
        raise ValueError(f"{where}: min {value[0]!r} > max {value[1]!r}")
    return value[0], value[1]


def _draw(rng: np.random.Generator, low: float, high: float) -> float | int:
    if isinstance(low, int) and isinstance(high, int):
        return int(rng.integers(low, high + 1))
    return float(rng.uniform(low, high))


def _grid(table: Mapping[str, Any]) -> list[dict[str, Any]]:
    axes = _axes(table, "grid.")
    for name, values in axes.items():
        if not isinstance(values, list):
            raise ValueError(f"grid.{name}: expected a list of values, got {brief(values)}")
        if not values:
            raise ValueError(f"grid.{name}: empty list (a grid axis needs at least one value)")
    combinations = math.prod(len(values) for values in axes.values())
    if combinations > MAX_CELLS:
        raise ValueError(f"grid: its lists make {combinations} cells, at most {MAX_CELLS}")
    names = list(axes)
    return [dict(zip(names, combo)) for combo in itertools.product(*(axes[n] for n in names))]


def _random(table: Mapping[str, Any]) -> list[dict[str, Any]]:
    table = dict(table)
    samples = _count(table.pop("samples", None), "random.samples")
    seed = check_seed(table.pop("seed", 0), "random.seed")
    ranges = {name: _range(f"random.{name}", v) for name, v in _axes(table, "random.").items()}
    rng = np.random.default_rng(seed)
    return [{name: _draw(rng, *ranges[name]) for name in sorted(ranges)} for _ in range(samples)]


@dataclass(frozen=True)
class Randomizer:
    """A spec's ``[randomize]`` table: the domain randomisation drawn per seed (also ``FollowerTwin-v0``'s)."""

    seed: int
    ranges: dict[str, tuple[tuple[float, float], bool]]
    """axis -> ((min, max), scale: a factor on the cell's value)."""

    @classmethod
    def parse(cls, table: Mapping[str, Any]) -> "Randomizer":
        table = dict(table)
        seed = check_seed(table.pop("seed", 0), "randomize.seed")
        ranges = {}
        for name, value in _flatten(table, _is_range).items():
            try:
                check_axis(name)
            except ValueError as err:
                raise ValueError(f"randomize.{err}") from None
            if name in RUN_AXES:
                raise ValueError(f"randomize.{name}: only numeric params, camera, exposure, twin, scene "
                                 "and fault axes can be randomised")
            scaled = isinstance(value, dict)
            ranges[name] = (_range(f"randomize.{name}", value["scale"] if scaled else value), scaled)
        return cls(seed, ranges)

    def draw(self, axes: dict[str, Any]) -> dict[str, Any]:
        """The cell's axes with the randomised ones drawn from (this table's seed, the cell's seed)."""
        if not self.ranges:
            return axes
        rng = np.random.default_rng([self.seed, axes.get("seed", 0)])
        base = run_config(axes) if any(scaled for _, scaled in self.ranges.values()) else None
        drawn = dict(axes)
        for name in sorted(self.ranges):
            (low, high), scaled = self.ranges[name]
            value = _draw(rng, float(low), float(high))
            drawn[name] = value * axis_value(base, name) if scaled else value
        return drawn


def build_spec(data: dict[str, Any], name: str = "sweep") -> SweepSpec:
    """The cells of a parsed spec; ``ValueError`` names the table and the key."""
    seeds = _seeds(data.get("seeds", 1))
    common = _axes({k: v for k, v in data.items() if k not in TABLES + ("seeds", "name")}, "")
    tests = data.get("test")
    if not isinstance(tests, list) or not tests or not all(isinstance(t, dict) for t in tests):
        raise ValueError("test: expected one or more [[test]] tables")
    grid = _grid(data.get("grid", {}))
    samples = _random(data["random"]) if "random" in data else [{}]
    randomizer = Randomizer.parse(data.get("randomize", {}))
    total = len(tests) * len(grid) * len(samples) * len(seeds)
    if total > MAX_CELLS:
        raise ValueError(f"the spec makes {total} cells ({len(tests)} tests x {len(grid)} grid points x "
                         f"{len(samples)} samples x {len(seeds)} seeds), at most {MAX_CELLS}")
    cells: list[Cell] = []
    seen: dict[str, tuple[int, str]] = {}
    for t, test in enumerate(tests):
        test = dict(test)
        test_name = test.pop("name", None) or f"test{t}"
        fixed = {**common, **_axes(test, f"test.{test_name}.")}
        for point, (s, sample), seed in itertools.product(grid, enumerate(samples), seeds):
            axes = {**AXIS_DEFAULTS, **fixed, **point, **sample, "seed": seed}
            try:
                axes = randomizer.draw(axes)
                controller = run_config(axes).controller
            except ValueError as err:
                raise ValueError(f"test {test_name}: {err}") from None
            sha256 = None
            if controller is not None:  # the file's absolute path, for workers in any folder
                axes["controller"] = controller
                sha256 = resolve(controller).sha256
            cell = Cell(len(cells), test_name, s, axes, sha256)
            if cell.key in seen:
                other, other_name = seen[cell.key]
                raise ValueError(f"test {test_name}: " + ("two of its cells make the same run (a [grid] list holds a "
                                                          "value twice)" if other == t else
                                                          f"makes the same runs as test {other_name}"))
            seen[cell.key] = (t, test_name)
            cells.append(cell)
    names = sorted({n for c in cells for n in c.axes})
    swept = tuple(n for n in names if len({json.dumps(c.axes.get(n)) for c in cells}) > 1
                  and n not in dict.fromkeys(randomizer.ranges) and n != "seed")
    claims = data.get("claims", {})
    return SweepSpec(str(data.get("name", name)), tuple(cells),
                     (("test",) if len(tests) > 1 else ()) + swept, claims)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and expand a spec file; errors start with its path."""
    return load_toml(path, lambda data: build_spec(data, Path(path).stem), "sweep spec")

