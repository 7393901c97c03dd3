"""Run the whole controller over a recorded run and say how far it is from the recorded log.

The ``follower-replay`` command (``controller.replay`` holds the replay itself):

    follower-replay RUN_DIR [--preset P] [--params FILE] [--no-kalman] [--from-log] [--out OUT.csv]

Without ``--from-log`` every frame of ``frames.npz`` goes through ``Follower.step``; with it, the
log's own measurements feed the filter and the law (``controller.replay``).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Optional, Sequence

from controller.replay import DEFAULT_PRESET, compare, format_comparison, replay
from controller.runlog import PARAMS_NAME, load_run
from controller.telemetry import TelemetryWriter


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="follower-replay", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", help="folder with frames.npz and telemetry.csv")
    ap.add_argument("--preset", help=f"parameter preset (paper, flown2019); default: the run's own {PARAMS_NAME}, "
                                     f"else {DEFAULT_PRESET}")
    ap.add_argument("--params", help=f"TOML params file on top of its own preset line, else of --preset, else of "
                                     f"{DEFAULT_PRESET} (replaces the run's {PARAMS_NAME})")
    ap.add_argument("--no-kalman", action="store_true", help="replay with the filter off")
    ap.add_argument("--from-log", action="store_true", help="feed the logged measurements instead of detecting")
    ap.add_argument("--out", help="write the replayed telemetry CSV here")
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    from controller.car.config import choose_checked  # only the command checks [car]; importing replay loads no car

    args = _parser().parse_args(argv)
    try:
        run = load_run(args.run_dir)
        choice, _ = choose_checked(args.params, args.preset, DEFAULT_PRESET, recorded=run.path / PARAMS_NAME)
        params, source_of_params = choice.params, f"params: {choice.source}"
        rp = replay(run, params, kalman=False if args.no_kalman else None, from_log=args.from_log)
    except ValueError as err:
        print(f"replay: {err}", file=sys.stderr)
        return 2
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        with TelemetryWriter(args.out, flush_every_row=False) as writer:
            for record in rp.records:
                writer.write(record)
    source = "logged measurements" if args.from_log else "detection on frames.npz"
    print(f"replay of {run.path} ({source}, filter {'on' if rp.kalman_on else 'off'})")
    print(source_of_params)
    print(format_comparison(compare(rp)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
