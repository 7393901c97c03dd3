"""``twin run``'s folder: the closed loop (``twin.run.run``), then range_angle.png and run.mp4 in it."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from controller.runfolder import RunFolder
from twin.run import RunConfig, RunResult, run


def run_and_write(config: RunConfig, out_dir: Path, *, plot: bool = True, video: bool = False,
                  overhead_factor: int = 1, progress: bool = False) -> RunResult:
    """``twin run``: the loop, then range_angle.png (``plot``) and run.mp4 (``video``), into ``out_dir``.

    The figure and the video appear with the run's other files, at the end (``twin.run.run``).
    """
    if video:
        from twin.viz.render import check_overhead_factor

        check_overhead_factor(overhead_factor)
    if video and not config.save_frames:
        config = replace(config, save_frames=True)

    def views(result: RunResult, folder: RunFolder) -> None:
        out_dir = folder.path
        if plot:
            from twin.viz.plots import range_angle_figure, save_figure

            title = f"{config.scenario.name}, filter {'on' if config.params.tracker.enabled else 'off'}"
            save_figure(range_angle_figure(result.columns, config.params.steering.desired_range_m, title),
                        folder.part(out_dir / "range_angle.png"))
        if video:
            from twin.viz.render import RunFrames, render_video

            frames = RunFrames(result.columns, result.frames, result.masks, config.camera.rate_hz,
                               config.params.perception.color)
            render_video(frames, folder.part(out_dir / "run.mp4"), overhead_factor=overhead_factor,
                         progress=progress)

    return run(config, out_dir, progress=progress, extras=views)
