"""claims.md: the report's claims (Section VI, Fig. 5) against a sweep's results, each with its interval.

A spec's ``[[claims.claim]]`` tables are data:

- ``kind = "rate"``: ``outcome`` (a yes/no column) is more often true in ``tests[0]`` than in
  ``tests[1]``, counted among the runs where ``among`` is true (all ok runs without it); both
  Wilson intervals and Newcombe's interval of the difference;
- ``kind = "mean_difference"``: the mean of ``outcome`` is larger in ``tests[0]`` than in
  ``tests[1]``; the runs are paired by seed (the same seed, the same world) and the mean of the
  differences has a bootstrap interval;
- ``kind = "mean"``: the mean of ``outcome`` in ``tests[0]`` is ``expected`` within ``tolerance``.

A claim is *supported* when its 95 % interval lies on the claimed side (inside the tolerance),
*contradicted* when it lies wholly on the other, and *not settled* otherwise.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa

from twin.sweep.aggregate import Estimate, bootstrap_mean, newcombe, wilson

KINDS = ("rate", "mean_difference", "mean")


def check_claims(claims: dict[str, Any], tests: set[str], columns: set[str]) -> None:
    """``ValueError`` naming the key of a ``[claims]`` table that cannot be computed (before any run)."""
    entries = claims.get("claim", [])
    if not isinstance(entries, list) or not entries or not all(isinstance(c, dict) for c in entries):
        raise ValueError("claims.claim: expected one or more [[claims.claim]] tables")
    for i, claim in enumerate(entries):
        where, kind = f"claims.claim[{i}]", claim.get("kind")
        if kind not in KINDS:
            raise ValueError(f"{where}.kind: expected one of {list(KINDS)}, got {kind!r}")
        for key in ("outcome", "among"):
            if (key == "outcome" or key in claim) and claim.get(key) not in columns:
                raise ValueError(f"{where}.{key}: {claim.get(key)!r} is not a results column")
        named = claim.get("tests")
        if not isinstance(named, list) or len(named) != (1 if kind == "mean" else 2):
            raise ValueError(f"{where}.tests: expected {1 if kind == 'mean' else 2} test names, got {named!r}")
        unknown = [t for t in named if t not in tests]
        if unknown:
            raise ValueError(f"{where}.tests: no test named {unknown[0]!r}; the spec has {sorted(tests)}")


def _verdict(low: float, high: float, lo_ok: float, hi_ok: float) -> str:
    if lo_ok <= low and high <= hi_ok:
        return "supported"
    if high < lo_ok or low > hi_ok:
        return "contradicted"
    return "not settled"


def _ok_rows(rows: list[dict[str, Any]], test: str) -> list[dict[str, Any]]:
    return [r for r in rows if r["test"] == test and r["status"] == "ok"]


def _claim(rows: list[dict[str, Any]], claim: dict[str, Any]) -> list[str]:
    kind, outcome, tests = claim["kind"], claim["outcome"], claim["tests"]
    groups = [_ok_rows(rows, t) for t in tests]
    lines = [f"### {claim.get('text', outcome)}", ""]
    if kind == "rate":
        among = claim.get("among")
        counted = [[r for r in g if among is None or r[among]] for g in groups]
        rates = [wilson(sum(bool(r[outcome]) for r in g), len(g)) for g in counted]
        diff = newcombe(*rates)
        basis = f" among the runs where {among}" if among else ""
        lines += [f"- {t}: {outcome} in {round(e.value * e.n) if e.n else 0} of {e.n} runs{basis}: "
                  f"{e.text('.2f')}" for t, e in zip(tests, rates)]
        lines.append(f"- difference: {diff.text('+.2f')}")
        verdict = _verdict(diff.low, diff.high, 0.0, 1.0) if diff.n else "not settled"
    elif kind == "mean_difference":
        by_seed = [{r["seed"]: r[outcome] for r in g} for g in groups]
        seeds = sorted(set(by_seed[0]) & set(by_seed[1]))
        diff = bootstrap_mean([by_seed[0][s] - by_seed[1][s] for s in seeds])
        means = [bootstrap_mean(list(b.values())) for b in by_seed]
        lines += [f"- {t}: mean {outcome} {e.text('.3f')} ({e.n} runs)" for t, e in zip(tests, means)]
        lines.append(f"- paired by seed ({diff.n} pairs), {tests[0]} - {tests[1]}: {diff.text('+.3f')}")
        verdict = _verdict(diff.low, diff.high, 0.0, float("inf")) if diff.n else "not settled"
    else:
        expected, tolerance = float(claim.get("expected", 0.0)), float(claim.get("tolerance", 0.0))
        mean: Estimate = bootstrap_mean([r[outcome] for r in groups[0]])
        lines.append(f"- {tests[0]}: mean {outcome} {mean.text('.3f')} ({mean.n} runs); "
                     f"claimed {expected:g} +- {tolerance:g}")
        verdict = _verdict(mean.low, mean.high, expected - tolerance, expected + tolerance) if mean.n else "not settled"
    lines += ["", f"**{verdict}**", ""]
    return lines


def write_claims(table: pa.Table, claims: dict[str, Any], path: Path) -> Path:
    """claims.md of the spec's ``[claims]`` table; 95 % intervals throughout."""
    check_claims(claims, set(table.column("test").to_pylist()), set(table.column_names))
    entries = claims["claim"]
    rows = table.to_pylist()
    lines = ["# The report's claims in the twin", "", str(claims.get("intro", "")).strip(), "",
             "Intervals are 95 %: Wilson for rates, Newcombe for their differences, percentile "
             "bootstrap for means.", ""]
    for claim in entries:
        lines += _claim(rows, claim)
    path = Path(path)
    path.write_text("\n".join(lines))
    return path
