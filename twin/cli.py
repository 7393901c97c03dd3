"""The ``twin`` command: run scenarios of the digital twin, render their videos, run the report.

    twin run circle --out out/circle --video
    twin run left-turn --no-kalman --seed 3 --camera-hz 15 --save-frames
    twin render out/circle --overhead-factor 3
    twin report --out out/report
    twin list

Errors a user can cause (an unknown scenario, a bad params file, no working OpenGL)
end with one line on stderr and exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Optional, Sequence

EXIT_USAGE = 2


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``report``."""
    parser.add_argument("--preset", default="paper", help="controller preset: paper (default) or flown2019")
    parser.add_argument("--params", type=Path, help="controller params TOML (on top of --preset)")
    parser.add_argument("--seed", type=int, default=0, help="seed of frame jitter and sensor noise (default 0)")
    parser.add_argument("--camera-hz", type=float, help="camera frame rate, 5-15 Hz on the car (default 10)")
    parser.add_argument("--jitter", type=float, help="std of the frame interval, s (default 0.02)")
    parser.add_argument("--latency", type=float, help="capture-to-command latency, s (default 0.1)")
    parser.add_argument("--overhead-factor", type=int, default=1,
                        help="overhead frames per camera frame in the video (default 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="twin", description="MuJoCo digital twin of the 2019 follower car.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario in closed loop with the controller")
    run.add_argument("scenario", help="circle, left-turn, sporadic-obscuration or straight (see `twin list`)")
    run.add_argument("--no-kalman", action="store_true", help="steer from the raw measurement (filter off)")
    run.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    run.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    run.add_argument("--save-frames", action="store_true", help="also write frames.npz (camera, mask, frame) for python -m controller.replay")
    run.add_argument("--video", action="store_true", help="also write run.mp4 (implies --save-frames)")
    run.add_argument("--set", action="append", default=[], metavar="AXIS=VALUE",
                     help="set an axis of twin.axes, e.g. fault.drop_probability=0.1 or scene.light_level=0.7")
    _add_run_options(run)
    run.set_defaults(handler=_run)
    render = commands.add_parser("render", help="write run.mp4 of a finished run (needs its frames.npz)")
    render.add_argument("run_dir", type=Path, help="a `twin run` output folder")
    render.add_argument("--out", type=Path, help="video path (default RUN_DIR/run.mp4)")
    render.add_argument("--overhead-factor", type=int, default=1, help="overhead frames per camera frame (default 1)")
    render.add_argument("--quiet", action="store_true", help="no progress bar")
    render.set_defaults(handler=_render)
    report = commands.add_parser("report", help="the report's five Fig. 5 tests: videos, figure, table")
    report.add_argument("--out", type=Path, default=Path("out/report"), help="output folder (default out/report)")
    _add_run_options(report)
    report.set_defaults(handler=_report)
    commands.add_parser("list", help="list the scenarios").set_defaults(handler=lambda args: _list())
    from calibration.cli import add_commands  # drive, calibrate, camera-fit, motion-fit

    add_commands(commands)
    from twin.sweep_cli import add_command as add_sweep  # twin sweep

    add_sweep(commands)
    return parser


def _one_line(summary: dict) -> str:
    return (f"{summary['scenario']} (filter {'on' if summary['kalman'] else 'off'}): "
            f"mean range {summary['mean_range_m']:.2f} m (r_d {summary['desired_range_m']:.2f}), "
            f"rms angle {summary['rms_angle_deg']:.1f} deg, visible {100 * summary['visible_fraction']:.0f} %, "
            f"longest blind {summary['longest_blind_s']:.1f} s{', lost at the end' if summary['lost_at_end'] else ''}; "
            f"{summary['duration_s']:.0f} s simulated in {summary['wall_s']:.1f} s ({summary['realtime_factor']:.0f}x)")


def _load_mujoco() -> None:
    """Import MuJoCo, turning a broken OpenGL backend (it fails at import) into ``NoGLBackend``."""
    from twin.gl import NoGLBackend

    try:
        import mujoco  # noqa: F401  (the import is the check)
    except Exception as err:  # MuJoCo raises AttributeError/ImportError/RuntimeError for a bad MUJOCO_GL
        raise NoGLBackend(f"MuJoCo cannot load its OpenGL backend ({type(err).__name__}: {err}); "
                          "unset MUJOCO_GL or set it to egl, or install the backend's libraries "
                          "(Debian: libegl1 libgl1 libegl-mesa0 for EGL, libosmesa6 for OSMesa)") from err


def _progress(args: argparse.Namespace) -> bool:
    return not args.quiet and sys.stderr.isatty()


def _params_and_camera(args: argparse.Namespace):
    """The controller's params, the twin's physics (None: the model's) and the camera of the options."""
    from controller.params import load_params, preset
    from twin.camera import CameraConfig
    from twin.physics_params import load_physics

    params, physics = preset(args.preset), None
    if args.params is not None:
        params = load_params(args.params, base=params)
        physics = load_physics(args.params)
    given = {"rate_hz": args.camera_hz, "jitter_s": args.jitter, "latency_s": args.latency}
    return params, physics, CameraConfig(**{k: v for k, v in given.items() if v is not None})


def _run_and_write(config, out_dir: Path, *, video: bool, overhead_factor: int, progress: bool):
    """Run, then write range_angle.png and, with ``video``, run.mp4 beside the telemetry."""
    from twin.plots import range_angle_figure, save_figure
    from twin.render import RunFrames, render_video
    from twin.run import run

    result = run(config, out_dir, progress=progress)
    title = f"{config.scenario.name}, filter {'on' if config.params.tracker.enabled else 'off'}"
    save_figure(range_angle_figure(result.columns, config.params.steering.desired_range_m, title),
                out_dir / "range_angle.png")
    if video:
        frames = RunFrames(result.columns, result.frames, result.masks, config.camera.rate_hz,
                           config.params.perception.color)
        render_video(frames, out_dir / "run.mp4", overhead_factor=overhead_factor, progress=progress)
    return result


def _run(args: argparse.Namespace) -> None:
    _load_mujoco()
    from twin.run import RunConfig
    from twin.scenarios import get_scenario

    scenario = get_scenario(args.scenario)
    params, physics, camera = _params_and_camera(args)
    if args.no_kalman:
        params = dataclasses.replace(params, tracker=dataclasses.replace(params.tracker, enabled=False))
    config = RunConfig(scenario, params, camera, seed=args.seed, duration_s=args.duration,
                       save_frames=args.save_frames or args.video, physics=physics)
    if args.set:
        from twin.axes import apply_axes, parse_setting

        config = apply_axes(config, dict(parse_setting(s) for s in args.set))
    result = _run_and_write(config, args.out, video=args.video, overhead_factor=args.overhead_factor,
                            progress=_progress(args))
    print(_one_line(result.summary))
    written = ["telemetry.csv", "summary.json", "range_angle.png"]
    written += ["frames.npz"] if config.save_frames else []
    written += ["run.mp4"] if args.video else []
    print(f"wrote {', '.join(str(args.out / name) for name in written)}")


def _render(args: argparse.Namespace) -> None:
    _load_mujoco()
    from twin.render import render_run_dir

    path = render_run_dir(args.run_dir, args.out, overhead_factor=args.overhead_factor, progress=_progress(args))
    print(f"wrote {path}")


def _report(args: argparse.Namespace) -> None:
    _load_mujoco()
    from twin.report import write_report

    params, physics, camera = _params_and_camera(args)

    def run_one(config, out_dir: Path):
        result = _run_and_write(config, out_dir, video=True, overhead_factor=args.overhead_factor,
                                progress=_progress(args))
        print(_one_line(result.summary))
        return result

    path = write_report(args.out, params, camera, args.seed, run_one, physics=physics,
                        preset_name=None if args.params else args.preset)
    print(f"wrote {path} and {args.out / 'fig5.png'}")


def _list() -> None:
    from twin.scenarios import SCENARIOS

    for scenario in SCENARIOS.values():
        print(f"{scenario.name:22s} {scenario.duration_s:4.0f} s  {scenario.description}")


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``twin``; returns the exit code."""
    from twin.gl import NoGLBackend, choose_backend

    choose_backend()  # before anything imports MuJoCo (the parser's commands and dm_control do)
    args = _parser().parse_args(argv)
    from dm_control.rl.control import PhysicsError

    try:
        code = args.handler(args)
    except (ValueError, NoGLBackend, OSError) as err:
        print(f"twin: {err}", file=sys.stderr)
        return EXIT_USAGE
    except PhysicsError as err:  # MuJoCo's warning that the state blew up, as dm_control raises it
        source = f" of {args.params}" if getattr(args, "params", None) else ""
        print(f"twin: the simulation diverged ({str(err).splitlines()[0]}); check the [twin] values{source}",
              file=sys.stderr)
        return EXIT_USAGE
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
