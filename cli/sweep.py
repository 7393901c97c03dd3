"""The ``twin sweep`` command: parse, run the sweep, write the summary (and claims), print one line.

    twin sweep sweeps/fig5_claims.toml --out out/claims
    twin sweep spec.toml --address auto --resume
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from twin.sim.limits import CONNECT_TIMEOUT_S, MAX_CELLS, MAX_DURATION_S, MAX_SEED

EXIT_INTERRUPTED = 130


def add_commands(commands: argparse._SubParsersAction) -> None:
    """Register ``twin sweep``."""
    sweep = commands.add_parser("sweep", help="many runs over seeds, params, randomisation and faults, on Ray")
    sweep.add_argument("spec", type=Path, help="the sweep spec (TOML), e.g. sweeps/fig5_claims.toml: seeds "
                                               f"0-{MAX_SEED}, at most {MAX_CELLS} cells (tests x grid x samples x "
                                               f"seeds), each run at most {MAX_DURATION_S:g} s")
    sweep.add_argument("--out", type=Path, help="output folder (default out/sweep-SPECNAME)")
    sweep.add_argument("--address", help="join a running Ray cluster: auto or HOST:PORT (default: a local one); "
                                         f"one that does not answer is refused within {CONNECT_TIMEOUT_S:g} s, one "
                                         "that answers but is no Ray head within about a minute")
    sweep.add_argument("--workers", type=int, help="workers (default: one per core of the cluster)")
    sweep.add_argument("--resume", action="store_true", help="skip the cells already in OUT/results.csv")
    sweep.add_argument("--keep-runs", action="store_true",
                       help="keep every run's folder in OUT/runs/KEY (failed ones are always kept)")
    sweep.add_argument("--group-by", help="comma-separated axes of summary.md (default: the swept ones)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    from twin.sweep.aggregate import check_group_by, write_summary
    from twin.sweep.claim_check import check_claims, write_claims
    from twin.sweep.ray_sweep import run_sweep, spec_columns
    from twin.sweep.spec import load_spec

    spec = load_spec(args.spec)
    columns = list(spec_columns(spec))
    if spec.claims:
        try:
            check_claims(spec.claims, {c.test for c in spec.cells}, set(columns),
                         [{"test": c.test, **c.axes} for c in spec.cells])
        except ValueError as err:
            raise ValueError(f"{args.spec}: {err}") from None
    out = args.out or Path("out") / f"sweep-{spec.name}"
    axes = args.group_by.split(",") if args.group_by else list(spec.swept)
    check_group_by(axes, columns)
    try:
        report = run_sweep(spec, out, address=args.address, workers=args.workers, resume=args.resume,
                           keep_runs=args.keep_runs, progress=not args.quiet and sys.stderr.isatty())
    except KeyboardInterrupt:  # the finished cells are in results.csv and results.parquet
        print(f"twin: interrupted; the finished cells are in {out}, go on with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    from twin.sweep.results import read_results

    table = read_results(out)
    written = write_summary(table, axes, out)
    if spec.claims:
        written.append(write_claims(table, spec.claims, out / "claims.md"))
    from twin.viz.page import PAGE_NAME, sweep_page, write_page

    page = write_page(sweep_page(out, spec.name), out / PAGE_NAME)
    print(f"{report.cells} cells: {report.ran} run ({report.failed} failed), {report.skipped} already done; "
          f"{report.wall_s:.1f} s on {report.workers} workers after {report.ray_start_s:.1f} s "
          "of Ray's and the workers' start-up")
    print(f"wrote {out / 'results.parquet'}, {out / 'results.csv'}, " + ", ".join(str(p) for p in written[:2])
          + (f", {written[-1]}" if spec.claims else "") + f", {page}")
    return 0
