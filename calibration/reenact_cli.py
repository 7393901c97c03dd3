"""``twin reenact RUN_DIR``: a recorded run replayed in closed loop along its truck's path, and compared.

    twin reenact data/real_runs/leftTurnKalman --out out/reenact_ltk --video

Writes the twin's run folder ``OUT/twin`` and, beside it, ``leader_path.csv``, ``compare.csv``,
``compare.png``, ``reenact.json`` (and ``reenact.mp4``); prints the comparison's numbers
(``calibration.reenact``). Bad input raises ``ValueError``: one line and exit code 2.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from calibration.ball_disc import RangeScale


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _positive(text: str) -> int:
    value = _seed(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be >= 1")
    return value


def _span_text(spans: list) -> str:
    return ", ".join(f"{start:.2f} s for {length:.2f} s" for start, length in spans) or "none"


def _scale_text(scale: RangeScale) -> str:
    """The range scale and where it came from (``calibration.ball_disc.RangeScale``)."""
    why = {"frames": f"the ball's disc over {scale.frames} of the run's frames",
           "given": "--range-scale", "no frames": "the run has no frames to measure it on",
           "few frames": f"{scale.frames} frame(s) with a disc: too few to measure it"}[scale.source]
    return f"{scale.scale:.3f} ({why})"


def _claims(args: argparse.Namespace, out: Path) -> int:
    import csv

    from calibration.reenact import CLAIM_COLUMNS, claims_text, prepare, seed_runs
    from controller.runfolder import RunFolder

    reenactment, _ = prepare(args.run_dir, params_file=args.params, preset_name=args.preset,
                             leader_path_csv=args.leader_path, range_scale_given=args.range_scale)
    rows = seed_runs(reenactment, args.seeds)
    lines = [f"{args.run_dir} re-enacted over seeds 0-{args.seeds - 1} ({reenactment.params_source}, physics "
             f"{'model' if reenactment.physics is None else '[twin] table'}, truck path from the "
             f"{reenactment.path_source}"
             + ("" if reenactment.range_scale is None else f", logged range x {_scale_text(reenactment.range_scale)}")
             + ")", *claims_text(rows)]
    with RunFolder(out, clears=("claims.csv", "claims.md")) as folder:
        with open(folder.part(out / "claims.csv"), "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, CLAIM_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        folder.part(out / "claims.md").write_text("\n\n".join(lines) + "\n", encoding="utf-8")
        folder.commit()
    print("\n".join(lines))
    print(f"wrote {out / 'claims.csv'}, {out / 'claims.md'}")
    return 0


def _reenact(args: argparse.Namespace) -> int:
    from calibration.reenact import reenact, summary

    out = args.out or Path("out") / "reenact" / Path(args.run_dir).resolve().name
    if args.seeds is not None:
        return _claims(args, out)
    reenactment, compared = reenact(args.run_dir, out, params_file=args.params, preset_name=args.preset,
                                    leader_path_csv=args.leader_path, seed=args.seed,
                                    range_scale_given=args.range_scale, video=args.video, progress=not args.quiet)
    s = summary(reenactment, compared)
    print(f"{args.run_dir}: re-enacted with {s['params']} (filter {'on' if s['kalman'] else 'off'}), physics "
          f"{s['physics']}, truck path from the {s['leader_path']}, seed {s['seed']}")
    if reenactment.range_scale is not None:
        print(f"ball placed at the logged range x {_scale_text(reenactment.range_scale)}")
    print(f"visibility agrees on {100 * s['visibility_agreement']:.1f} % of {s['frames']} frames; "
          f"both see the ball in {s['both_visible_frames']}")
    print(f"blind spans: real {_span_text(s['real_blind_spans'])}; twin {_span_text(s['twin_blind_spans'])}")
    print(f"RMS over frames both see: range {s['rms_range_m']:.3f} m, angle {s['rms_angle_deg']:.2f} deg, "
          f"duty left {s['rms_duty_left']:.3f}, right {s['rms_duty_right']:.3f}")
    print(f"final range: real {s['real_final_range_m']:.2f} m, twin {s['twin_final_range_m']:.2f} m")
    print(f"wrote {out}")
    return 0


def add_reenact(subparsers: argparse._SubParsersAction) -> None:
    """Add ``reenact`` to the ``twin`` subparsers (importing nothing heavy: ``twin --help`` reads it)."""
    cmd = subparsers.add_parser("reenact", help="a recorded run in closed loop along its truck's path, "
                                                "compared with its log frame by frame")
    cmd.add_argument("run_dir", type=Path, help="run folder: the 2019 car's, `follower-car run`'s or `twin run`'s")
    cmd.add_argument("--out", type=Path, help="output folder (default out/reenact/RUN_NAME)")
    cmd.add_argument("--preset", help="controller preset (default: the run's params.toml, else flown2019)")
    cmd.add_argument("--params", help="params file on top of its own preset line, else of --preset, else of "
                                      "flown2019; its [twin] table sets the physics (default: the model's)")
    cmd.add_argument("--seed", type=_seed, help="seed of the sensor noise (default: the run's own, else 0)")
    cmd.add_argument("--leader-path", help="leader_path.csv to move the truck along instead of rebuilding it")
    cmd.add_argument("--range-scale", type=float, help="multiply the logged range by this to place the ball "
                                                        "(default: measured on the run's frames, calibration/ball_disc.py)")
    cmd.add_argument("--video", action="store_true", help="also write reenact.mp4 (real | twin | mask | logs)")
    cmd.add_argument("--seeds", type=_positive, help="instead: N closed-loop runs with the filter on and N with it "
                                                     "off, on the camera's own clock; claims.csv and claims.md")
    cmd.add_argument("--quiet", action="store_true", help="no progress bar")
    cmd.set_defaults(handler=_reenact)
