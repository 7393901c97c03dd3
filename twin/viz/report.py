"""``twin report``: the report's five tests (Fig. 5) run in the twin, with videos, figures and tables.

The tests: the 30 s circle with the filter, the left turn with and without it, the
sporadic obscuration with and without it, twice: on the invented scenarios and on those
rebuilt from the 2019 runs (``circle-2019``, ``left-turn-2019``, ``sporadic-obscuration-2019``).
Each goes to ``OUT/<name>/`` (telemetry, summary, frames, range_angle.png, run.mp4);
``OUT/fig5.png`` and ``OUT/fig5_2019.png`` lay them out like Fig. 5 and ``OUT/report.md``
tabulates their summary numbers; ``OUT/index.html`` shows them all (``twin.viz.page``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

from controller.params import Params
from controller.runfolder import RunFolder
from twin.run import RunConfig, RunResult
from twin.scenario.catalog import get_scenario
from twin.sim.camera_config import CameraConfig
from twin.sim.chassis_params import ChassisParams
from twin.viz.page import PAGE_NAME, folder_page, write_page
from twin.viz.plots import fig5_figure, save_figure
from twin.viz.run_outputs import run_and_write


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

def _on_2019(test: ReportTest) -> ReportTest:
    """A Fig. 5 test on its scenario rebuilt from the 2019 run (``NAME-2019``)."""
    scenario = f"{test.scenario}-2019"
    return ReportTest(test.name.replace(test.scenario, scenario, 1), f"2019 {test.title}", scenario, test.kalman)


FIG5_2019_TESTS = tuple(_on_2019(test) for test in FIG5_TESTS)
"""The same five tests on the scenarios rebuilt from the 2019 runs (``twin/scenario/scenario_data``)."""


@dataclass(frozen=True)
class ReportFigure:
    """One Fig. 5 figure of the report: its file, its heading in report.md, its tests."""

    file: str
    heading: str
    tests: tuple[ReportTest, ...]


REPORT_FIGURES = (
    ReportFigure("fig5.png", "The invented scenarios", FIG5_TESTS),
    ReportFigure("fig5_2019.png", "The scenarios rebuilt from the 2019 runs (the truck's recorded path and "
                                  "sheet, the 30 s circle's radius, speed and direction)", FIG5_2019_TESTS),
)

REPORT_OUTPUTS = tuple(f.file for f in REPORT_FIGURES) + ("report.md", "index.html")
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
               physics: Optional[ChassisParams] = None, preset_name: Optional[str] = None,
               params_path: Optional[Path] = None) -> RunConfig:
    """The run of one test: its scenario, the filter on or off."""
    return RunConfig(get_scenario(test.scenario), params.with_kalman(test.kalman), camera,
                     seed=seed, save_frames=True, chassis=physics, preset_name=preset_name, params_path=params_path)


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
                 figures: Sequence[ReportFigure] = REPORT_FIGURES, preset_name: Optional[str] = None,
                 physics: Optional[ChassisParams] = None, params_path: Optional[Path] = None, *,
                 overhead_factor: int = 1, progress: bool = False,
                 on_run: Optional[Callable[[RunResult], None]] = None) -> Path:
    """Run every figure's tests into ``out_dir/<name>/`` with ``twin.viz.run_outputs.run_and_write`` (figure and
    video), calling ``on_run(result)`` after each, then write each figure's PNG and report.md."""
    with RunFolder(out_dir, clears=REPORT_OUTPUTS) as folder:
        sections: list[str] = []
        for figure in figures:
            done: list[tuple[ReportTest, RunResult]] = []
            for test in figure.tests:
                config = config_for(test, params, camera, seed, physics, preset_name, params_path)
                done.append((test, run_and_write(config, folder.path / test.name, video=True,
                                                 overhead_factor=overhead_factor, progress=progress)))
                if on_run is not None:
                    on_run(done[-1][1])
            fig = fig5_figure([(t.title, r.columns) for t, r in done], params.steering.desired_range_m)
            save_figure(fig, folder.part(folder.path / figure.file))
            sections += [f"## {figure.heading}", "", markdown_table([(t, r.summary) for t, r in done]), "",
                         f"![Fig. 5]({figure.file})", ""]
        lines = [
            "# The report's Fig. 5 tests in the twin",
            "",
            f"Preset `{preset_name or 'custom'}`" + (f" with `{params_path}`" if params_path else "")
            + f", seed {seed}, camera {camera.rate_hz:g} Hz, "
            f"r_d = {params.steering.desired_range_m:g} m. Ranges and angles against the twin's truth; "
            "each test's folder holds its telemetry, summary, params, range_angle.png and run.mp4.",
            "",
            *sections,
        ]
        folder.part(folder.path / "report.md").write_text("\n".join(lines))
        tests = [f"{t.name}/{PAGE_NAME}" for figure in figures for t in figure.tests]
        write_page(folder_page("The report's Fig. 5 tests in the twin", markdown=["\n".join(lines[2:])],
                               files=["report.md", *tests]), folder.part(folder.path / PAGE_NAME))
        folder.commit()
    return folder.path / "report.md"
