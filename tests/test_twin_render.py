"""twin/viz/render.py, twin/viz/report.py and their CLI: videos read back with OpenCV, the report's files."""
import json

import numpy as np
import pytest

from cli import main
from controller.runlog import load_run
from controller.telemetry import read_telemetry
from tests.videos import read_video
from twin.viz.panels import TITLE_HEIGHT_PX
from twin.viz.render import frame_rates_hz, load_run_frames, pose_between
from twin.viz.video import FRAME_PANEL_SIZE_PX, HALF_WIDTH_PX, OVERHEAD_SIZE_PX, VIDEO_SIZE_PX


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("circle")
    assert main(["run", "circle", "--duration", "4", "--camera-hz", "12", "--video", "--quiet", "--out", str(out)]) == 0
    return out


def test_run_video_has_a_frame_per_camera_frame(circle_run):
    frames, fps = read_video(circle_run / "run.mp4")
    rows = len(read_telemetry(circle_run / "telemetry.csv")["t_s"])
    assert fps == pytest.approx(12.0)
    assert len(frames) == rows and abs(rows - 4 * 12) <= 5      # duration x rate, the clock jitters
    assert frames[0].shape == VIDEO_SIZE_PX + (3,)              # overhead | onboard x4, mask x4 over the log
    below_title, frame_w = TITLE_HEIGHT_PX, FRAME_PANEL_SIZE_PX[1]
    onboard = [f[below_title:below_title + FRAME_PANEL_SIZE_PX[0], HALF_WIDTH_PX:HALF_WIDTH_PX + frame_w].astype(int)
               for f in frames]
    assert np.abs(onboard[0] - onboard[-1]).mean() > 2          # the onboard view changes
    mask = [f[below_title:below_title + FRAME_PANEL_SIZE_PX[0], HALF_WIDTH_PX + frame_w:] for f in frames]
    assert any((m[..., 1] > 150).sum() > 20 for m in mask)      # the ball's mask is drawn (yellow)
    # The follower's trail grows over the run: pixels of the overhead view turned towards its colour (more
    # red, less blue: BGR as OpenCV reads them) since the first frame, below the legend.
    overhead = [f[TITLE_HEIGHT_PX + 140:TITLE_HEIGHT_PX + OVERHEAD_SIZE_PX[0], :HALF_WIDTH_PX].astype(int)
                for f in frames]
    trail = [int(((o[..., 2] - overhead[0][..., 2] > 15) & (o[..., 0] - overhead[0][..., 0] < -15)).sum())
             for o in overhead]
    assert trail[len(trail) // 4] + 100 < trail[len(trail) // 2] < trail[-1] - 100, trail[::8]
    assert (circle_run / "range_angle.png").stat().st_size > 10_000
    assert json.loads((circle_run / "summary.json").read_text())["ball"] == "yellow"


def test_render_at_a_higher_overhead_rate(circle_run, tmp_path):
    out = tmp_path / "fast.mp4"
    assert main(["render", str(circle_run), "--overhead-factor", "3", "--out", str(out), "--quiet"]) == 0
    frames, fps = read_video(out)
    rows = len(read_telemetry(circle_run / "telemetry.csv")["t_s"])
    assert fps == pytest.approx(36.0) and len(frames) == 3 * rows
    # Within one camera frame the onboard panel holds while the overhead view moves.
    onboard = (slice(TITLE_HEIGHT_PX, TITLE_HEIGHT_PX + FRAME_PANEL_SIZE_PX[0]),
               slice(HALF_WIDTH_PX + 10, HALF_WIDTH_PX + FRAME_PANEL_SIZE_PX[1] - 10))
    assert np.abs(frames[30][onboard].astype(int) - frames[31][onboard]).mean() < 1.0
    overhead = (slice(TITLE_HEIGHT_PX, None), slice(0, HALF_WIDTH_PX))
    assert np.abs(frames[30][overhead].astype(int) - frames[32][overhead]).mean() > 0.05


def test_render_needs_the_frames(tmp_path, capsys):
    assert main(["render", str(tmp_path)]) == 2
    assert "no telemetry.csv" in capsys.readouterr().err


def test_render_reads_the_folder_through_runlog_and_refuses_what_it_refuses(circle_run, tmp_path, capsys):
    import shutil

    folder = shutil.copytree(circle_run, tmp_path / "run")
    frames = load_run_frames(folder)
    assert np.array_equal(frames.camera[3], load_run(folder).camera[3]) and frames.camera_hz == 12.0
    with np.load(folder / "frames.npz") as npz:
        camera, mask, frame = npz["camera"], npz["mask"], npz["frame"]
    np.savez_compressed(folder / "frames.npz", camera=camera, mask=mask[:-1], frame=frame)  # one mask short
    assert main(["render", str(folder), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{folder / 'frames.npz'}: 'mask' must be (N, H, W) = {mask.shape} bool like the camera" in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    np.savez_compressed(folder / "frames.npz", camera=camera, mask=mask, frame=frame)
    (folder / "summary.json").write_text('{"camera_hz": "fast"}')
    assert main(["render", str(folder), "--quiet"]) == 2
    assert f"{folder / 'summary.json'}: unreadable (ValueError" in capsys.readouterr().err


def test_pose_interpolation_takes_the_short_way_round():
    cols = {"a_x_m": np.array([0.0, 1.0]), "a_y_m": np.array([0.0, 2.0]), "a_yaw_deg": np.array([170.0, -170.0])}
    p = pose_between(cols, "a", 0, 1, 0.5)
    assert (p.x_m, p.y_m) == (0.5, 1.0) and p.yaw_deg == pytest.approx(180.0)


def test_frame_rates():
    assert np.allclose(frame_rates_hz(np.array([0.0, 0.1, 0.3]))[1:], [10.0, 5.0])
    assert np.isnan(frame_rates_hz(np.array([0.0, 0.1]))[0])


def test_report_runs_the_five_fig5_tests(tmp_path):
    from twin.viz.report import REPORT_FIGURES

    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--quiet"]) == 0
    table = (out / "report.md").read_text()
    tests = [test for figure in REPORT_FIGURES for test in figure.tests]  # invented, then the 2019 runs'
    assert len(REPORT_FIGURES) == 2 and len(tests) == 10
    assert table.count("\n| ") == len(REPORT_FIGURES) + len(tests)  # a header per figure + one row per test
    for test in tests:
        assert test.title in table
        frames, _ = read_video(out / test.name / "run.mp4")
        assert len(frames) == len(read_telemetry(out / test.name / "telemetry.csv")["t_s"])
        summary = json.loads((out / test.name / "summary.json").read_text())
        assert summary["kalman"] is test.kalman and summary["scenario"] == test.scenario
    assert all((out / f.file).stat().st_size > 50_000 for f in REPORT_FIGURES)
    assert sorted(p.name for p in out.iterdir() if p.is_file()) == [".run.lock", "fig5.png", "fig5_2019.png",
                                                                      "index.html", "report.md"]
    assert all((out / test.name / "index.html").is_file() for test in tests)  # each test's folder has its page
    from tests.browser import page_problems

    problems = page_problems(out / "index.html")  # report.md as a page, its figures and every test's page
    assert [src for src, _ in problems["images"]] == [f.file for f in REPORT_FIGURES]
    assert not problems["broken_images"] and not problems["bad_links"]
    assert all((out / test.name / "params.toml").is_file() for test in tests)  # each test can be rerun
    # Without the filter the left turn is lost for good (with it, see test_twin_run: seed-dependent).
    without = json.loads((out / "left-turn-no-kalman" / "summary.json").read_text())
    assert without["lost_at_end"]
    without_2019 = json.loads((out / "left-turn-2019-no-kalman" / "summary.json").read_text())
    assert without_2019["lost_at_end"]  # the same on the truck's recorded path (measured 2026-12-15)
