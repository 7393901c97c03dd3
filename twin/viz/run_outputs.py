"""``twin run``'s folder: the closed loop (``twin.run.run``), then range_angle.png, run.mp4 and index.html in it."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Optional

from controller.runfolder import RunFolder
from twin.run import FrameObserver, RunConfig, RunResult, run


def run_and_write(config: RunConfig, out_dir: Path, *, plot: bool = True, video: bool = False,
                  overhead_factor: int = 1, progress: bool = False,
                  observer: Optional[FrameObserver] = None) -> RunResult:
    """``twin run``: the loop, then range_angle.png (``plot``), run.mp4 (``video``) and the folder's page
    index.html (``twin.viz.page``), into ``out_dir``.

    The figure, the video and the page appear with the run's other files, at the end (``twin.run.run``).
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
                               config.params.perception.color, config.params.perception)
            render_video(frames, folder.part(out_dir / "run.mp4"), overhead_factor=overhead_factor,
                         progress=progress)
        from controller.runlog import CSV_NAME, NPZ_NAME, PARAMS_NAME
        from twin.viz.page import PAGE_NAME, run_page, write_page

        files = [CSV_NAME, "summary.json", PARAMS_NAME] + ([NPZ_NAME] if config.save_frames else [])
        page = run_page(result.summary, folder.part(out_dir / PARAMS_NAME).read_text(encoding="utf-8"),
                        video="run.mp4" if video else None, figure="range_angle.png" if plot else None, files=files)
        write_page(page, folder.part(out_dir / PAGE_NAME))

    return run(config, out_dir, progress=progress, extras=views, observer=observer)
