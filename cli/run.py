"""``twin run``, ``render``, ``report`` and ``list``: run scenarios, render their videos, run the report, list.

    twin run circle --out out/circle --video
    twin run left-turn --no-kalman --seed 3 --camera-hz 15 --save-frames
    twin render out/circle --overhead-factor 3
    twin report --out out/report
    twin list

``add_commands(subparsers)`` adds them to the ``twin`` parser (``cli``). This module imports
no MuJoCo at its top (``twin --help`` and ``twin list`` read it): the handlers import what
they use. Bad options raise ``ValueError`` naming the option, before any simulation.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli.controller_option import add_controller_option
from cli.view import add_live_options, live_observer
from twin.sim.limits import MAX_DURATION_S, MAX_OVERHEAD_FACTOR, MAX_SEED, check_duration_s, check_seed


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``report``."""
    parser.add_argument("--preset", help="controller preset: paper (default) or flown2019")
    parser.add_argument("--params", type=Path, help="params TOML, on top of its own preset line, else of --preset; "
                                                    "its [twin] table sets the physics")
    parser.add_argument("--seed", type=int, default=0, help=f"seed of frame jitter and sensor noise, 0-{MAX_SEED} "
                                                           "(default 0)")
    from twin.sim.camera_config import CameraConfig  # plain data: --help loads no MuJoCo

    camera = CameraConfig()
    parser.add_argument("--camera-hz", type=float,
                        help=f"camera frame rate, 5-15 Hz on the car (default {camera.rate_hz:g})")
    parser.add_argument("--jitter", type=float, help=f"std of the frame interval, s (default {camera.jitter_s:g})")
    parser.add_argument("--latency", type=float, help=f"capture-to-command latency, s (default {camera.latency_s:g})")
    parser.add_argument("--overhead-factor", type=int, default=1,
                        help=f"overhead frames per camera frame in the video, 1-{MAX_OVERHEAD_FACTOR} (default 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``run``, ``render``, ``report`` and ``list`` to the ``twin`` subparsers."""
    run = subparsers.add_parser("run", help="run a scenario in closed loop with the controller", epilog=_set_keys())
    run.add_argument("scenario", help="circle, left-turn, sporadic-obscuration, straight, or a 2019 one: "
                                     "circle-2019, left-turn-2019, sporadic-obscuration-2019 (see `twin list`), "
                                     "or a scenario file PATH.toml (`twin make-scenario`)")
    run.add_argument("--no-kalman", action="store_true", help="steer from the raw measurement (filter off)")
    run.add_argument("--duration", type=float, help=f"simulated seconds (default: the scenario's; at most "
                                                    f"{MAX_DURATION_S:g})")
    run.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    run.add_argument("--save-frames", action="store_true",
                     help="also write frames.npz (camera, mask, frame) for follower-replay")
    run.add_argument("--video", action="store_true", help="also write run.mp4 (implies --save-frames)")
    run.add_argument("--physics", default="default",
                     help="how MuJoCo steps: default (2 ms, CG) or fast (4 ms, Newton: Section III within 1 %%)")
    run.add_argument("--set", action="append", default=[], metavar="AXIS=VALUE",
                     help="set an axis of twin.sweep.run_axes, e.g. fault.drop_probability=0.1 or "
                          "scene.light_level=0.7 (the keys: below)")
    add_live_options(run)
    add_controller_option(run)
    _add_run_options(run)
    run.set_defaults(handler=_run)
    render = subparsers.add_parser("render", help="write run.mp4 of a finished run (needs its frames.npz)")
    render.add_argument("run_dir", type=Path, help="a `twin run` output folder")
    render.add_argument("--out", type=Path, help="video path (default RUN_DIR/run.mp4)")
    render.add_argument("--overhead-factor", type=int, default=1,
                        help=f"overhead frames per camera frame, 1-{MAX_OVERHEAD_FACTOR} (default 1)")
    render.add_argument("--quiet", action="store_true", help="no progress bar")
    render.set_defaults(handler=_render)
    report = subparsers.add_parser("report",
                                   help="the report's five Fig. 5 tests, invented and 2019: videos, figures, tables")
    report.add_argument("--out", type=Path, default=Path("out/report"), help="output folder (default out/report)")
    _add_run_options(report)
    report.set_defaults(handler=_report)
    subparsers.add_parser("list", help="list the scenarios").set_defaults(handler=_list, needs_mujoco=False)


def _set_keys() -> str:
    """The keys of ``twin run --set`` (the axes of a sweep spec), listed from the dataclasses that own them."""
    import dataclasses

    from controller.params import preset
    from twin.scenario.faults import FaultConfig
    from twin.sim.camera_config import CameraConfig, ExposureConfig
    from twin.sim.chassis_params import ChassisParams
    from twin.sim.leader_config import LeaderConfig

    params = preset("paper")
    owners = {f"params.{section.name}": getattr(params, section.name) for section in dataclasses.fields(params)}
    owners.update(twin=ChassisParams, camera=CameraConfig, exposure=ExposureConfig, fault=FaultConfig,
                  leader=LeaderConfig)
    keys = [f"{prefix}.{f.name}" for prefix, owner in owners.items() for f in dataclasses.fields(owner)
            if f.name != "exposure"]
    return ("--set keys: " + ", ".join(keys) + "; and scene.FIELD, the room's look (twin.scenario.room_look). "
            "params.* are the controller's (controller/params.py), twin.* the follower's physics (a params file's "
            "[twin] table).")


def _one_line(summary: dict) -> str:
    return (f"{summary['scenario']} (filter {'on' if summary['kalman'] else 'off'}): "
            f"mean range {summary['mean_range_m']:.2f} m (r_d {summary['desired_range_m']:.2f}), "
            f"rms angle {summary['rms_angle_deg']:.1f} deg, visible {100 * summary['visible_fraction']:.0f} %, "
            f"longest blind {summary['longest_blind_s']:.1f} s{', lost at the end' if summary['lost_at_end'] else ''}; "
            f"{summary['duration_s']:.0f} s simulated in {summary['wall_s']:.1f} s ({summary['realtime_factor']:.0f}x)")


def _progress(args: argparse.Namespace) -> bool:
    return not args.quiet and sys.stderr.isatty()


def _check_options(args: argparse.Namespace) -> None:
    """Refuse a bad ``--seed``, ``--overhead-factor``, ``--duration`` or ``--out`` before anything runs."""
    from twin.viz.render import check_overhead_factor

    check_seed(args.seed, "--seed")
    check_overhead_factor(args.overhead_factor, "--overhead-factor")
    if getattr(args, "duration", None) is not None:
        check_duration_s(args.duration, "--duration")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out}: is a file, expected a folder")


def _params_and_camera(args: argparse.Namespace):
    """The params choice, the twin's physics (None: the model's) and the camera of the options."""
    from twin.sim.camera_config import CameraConfig
    from twin.sim.command_params import command_params

    choice, physics = command_params(args.params, args.preset)
    given = {"rate_hz": args.camera_hz, "jitter_s": args.jitter, "latency_s": args.latency}
    return choice, physics, CameraConfig(**{k: v for k, v in given.items() if v is not None})


def _run(args: argparse.Namespace) -> int:
    from controller.loader import load
    from twin.run import RunConfig
    from twin.scenario.catalog import get_scenario
    from twin.viz.run_outputs import run_and_write

    _check_options(args)
    scenario = get_scenario(args.scenario)
    choice, physics, camera = _params_and_camera(args)
    params = choice.params.with_kalman(False) if args.no_kalman else choice.params
    config = RunConfig(scenario, params, camera, seed=args.seed, duration_s=args.duration,
                       save_frames=args.save_frames or args.video or args.view, chassis=physics,
                       preset_name=choice.preset_name, params_path=args.params,
                       controller=None if args.controller is None else load(args.controller, params)[1].spec,
                       physics=args.physics)
    if args.set:
        from twin.sweep.run_axes import apply_axes, parse_setting

        config = apply_axes(config, dict(parse_setting(s) for s in args.set))
    with live_observer(args, config.camera.rate_hz) as observer:
        result = run_and_write(config, args.out, video=args.video, overhead_factor=args.overhead_factor,
                               progress=_progress(args), observer=observer)
    print(_one_line(result.summary))
    written = ["telemetry.csv", "summary.json", "params.toml", "range_angle.png"]
    written += ["frames.npz"] if config.save_frames else []
    written += ["run.mp4"] if args.video else []
    written += ["index.html"]
    print(f"wrote {', '.join(str(args.out / name) for name in written)}")
    return 1 if result.summary["safe_stop"] else 0


def _render(args: argparse.Namespace) -> None:
    from twin.viz.render import check_overhead_factor, render_run_dir

    check_overhead_factor(args.overhead_factor, "--overhead-factor")
    path = render_run_dir(args.run_dir, args.out, overhead_factor=args.overhead_factor, progress=_progress(args))
    print(f"wrote {path}")


def _report(args: argparse.Namespace) -> None:
    from twin.viz.report import REPORT_FIGURES, write_report

    _check_options(args)
    choice, physics, camera = _params_and_camera(args)
    path = write_report(args.out, choice.params, camera, args.seed, physics=physics, preset_name=choice.preset_name,
                        params_path=args.params, overhead_factor=args.overhead_factor,
                        progress=_progress(args), on_run=lambda result: print(_one_line(result.summary)))
    print(f"wrote {path} and {', '.join(str(args.out / f.file) for f in REPORT_FIGURES)}")


def _list(args: argparse.Namespace) -> None:
    from twin.scenario.catalog import SCENARIOS

    for scenario in SCENARIOS.values():
        print(f"{scenario.name:26s} {scenario.duration_s:4.0f} s  {scenario.description}")
