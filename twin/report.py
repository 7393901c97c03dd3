"""``twin report``: the report's five tests (Fig. 5) run in the twin, with videos, one figure and a table.

The tests: the 30 s circle with the filter, the left turn with and without it, the
sporadic obscuration with and without it. Each goes to ``OUT/<name>/`` (telemetry,
summary, frames, range_angle.png, run.mp4); ``OUT/fig5.png`` lays them out like Fig. 5
and ``OUT/report.md`` tabulates their summary numbers.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

from controller.params import Params
from controller.runfolder import RunFolder
from twin.camera import CameraConfig
from twin.physics_params import FollowerPhysics
from twin.plots import fig5_figure, save_figure
from twin.run import RunConfig, RunResult, run_and_write
from twin.scenarios import get_scenario


@dataclass(frozen=True)
class ReportTest:
    name: str
    title: str
    scenario: str
    kalman: bool


FIG5_TESTS = (
    ReportTest("circle-kalman", "30 s circle, Kalman on", "circle", True),
    ReportTest("left-turn-kalman", "left turn, Kalman on", "left-turn", True),
    ReportTest("left-turn-no-kalman", "left turn, Kalman off", "left-turn", False),
    ReportTest("sporadic-obscuration-kalman", "sporadic obscuration, Kalman on", "sporadic-obscuration", True),
    ReportTest("sporadic-obscuration-no-kalman", "sporadic obscuration, Kalman off", "sporadic-obscuration", False),
)

REPORT_OUTPUTS = ("fig5.png", "report.md")
"""The report's own files in its folder (each test's are in its subfolder)."""

TABLE_COLUMNS = (
    ("mean_range_m", "mean range (m)", ".3f"),
    ("rms_range_error_m", "rms range - r_d (m)", ".3f"),
    ("rms_angle_deg", "rms angle (deg)", ".1f"),
    ("visible_fraction", "visible", ".1%"),
    ("longest_blind_s", "longest blind (s)", ".2f"),
    ("lost_at_end", "lost at end", ""),
    ("kf_rms_range_error_m", "filter range err (m)", ".3f"),
    ("kf_rms_angle_error_deg", "filter angle err (deg)", ".1f"),
    ("realtime_factor", "x real time", ".0f"),
)


def config_for(test: ReportTest, params: Params, camera: CameraConfig, seed: int,
               physics: Optional[FollowerPhysics] = None, preset_name: Optional[str] = None,
               params_path: Optional[Path] = None) -> RunConfig:
    """The run of one test: its scenario, the filter on or off."""
    return RunConfig(get_scenario(test.scenario), params.with_kalman(test.kalman), camera,
                     seed=seed, save_frames=True, physics=physics, preset_name=preset_name, params_path=params_path)


def markdown_table(rows: Sequence[tuple[ReportTest, dict]]) -> str:
    """One line per test with the summary numbers of ``TABLE_COLUMNS``."""
    head = "| test | " + " | ".join(label for _, label, _ in TABLE_COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(TABLE_COLUMNS) + 1)]
    for test, summary in rows:
        cells = []
        for key, _, spec in TABLE_COLUMNS:
            value = summary.get(key)
            cells.append("-" if value is None else (("yes" if value else "no") if spec == "" else format(value, spec)))
        lines.append(f"| {test.title} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_report(out_dir: Path, params: Params, camera: CameraConfig, seed: int,
                 tests: Sequence[ReportTest] = FIG5_TESTS, preset_name: Optional[str] = None,
                 physics: Optional[FollowerPhysics] = None, params_path: Optional[Path] = None, *,
                 overhead_factor: int = 1, progress: bool = False,
                 on_run: Optional[Callable[[RunResult], None]] = None) -> Path:
    """Run every test into ``out_dir/<name>/`` with ``twin.run.run_and_write`` (figure and video),
    calling ``on_run(result)`` after each, then write fig5.png and report.md."""
    with RunFolder(out_dir, clears=REPORT_OUTPUTS) as folder:
        done: list[tuple[ReportTest, RunResult]] = []
        for test in tests:
            config = config_for(test, params, camera, seed, physics, preset_name, params_path)
            done.append((test, run_and_write(config, folder.path / test.name, video=True,
                                             overhead_factor=overhead_factor, progress=progress)))
            if on_run is not None:
                on_run(done[-1][1])
        fig = fig5_figure([(t.title, r.columns) for t, r in done], params.steering.desired_range_m)
        save_figure(fig, folder.part(folder.path / "fig5.png"))
        lines = [
            "# The report's Fig. 5 tests in the twin",
            "",
            f"Preset `{preset_name or 'custom'}`" + (f" with `{params_path}`" if params_path else "")
            + f", seed {seed}, camera {camera.rate_hz:g} Hz, "
            f"r_d = {params.steering.desired_range_m:g} m. Ranges and angles against the twin's truth; "
            "each test's folder holds its telemetry, summary, params, range_angle.png and run.mp4.",
            "",
            markdown_table([(t, r.summary) for t, r in done]),
            "",
            "![Fig. 5](fig5.png)",
            "",
        ]
        folder.part(folder.path / "report.md").write_text("\n".join(lines))
        folder.commit()
    return folder.path / "report.md"
