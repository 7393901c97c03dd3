"""twin/viz/page.py: each folder's index.html, opened in headless Chromium: every image and the video
load, every link points at a file of the folder (relative), and the page says what the run was."""
import pytest

from tests.browser import page_problems
from twin.viz.page import folder_page, markdown_html, write_page


def test_markdown_html_knows_the_forms_this_project_writes():
    text = ("# Sweep summary\n\n10 runs, **0 failed**, `ok`.\n\n| test | runs |\n|---|---|\n| a<b | 2 |\n\n"
            "- one\n- two\n\n![test](plots/test.png)\n")
    out = markdown_html(text)
    assert "<h2>Sweep summary</h2>" in out and "<strong>0 failed</strong>" in out and "<code>ok</code>" in out
    assert "<th>test</th>" in out and "<td>a&lt;b</td>" in out and "---" not in out
    assert "<ul><li>one</li><li>two</li></ul>" in out and '<img src="plots/test.png" alt="test">' in out


def test_page_escapes_what_it_shows(tmp_path):
    page = folder_page('a <b> & "c"', figures=[("x y.png", "<fig>")], tables=[("t", [("<k>", 0.123456)])])
    html = write_page(page, tmp_path / "index.html").read_text()
    assert "<b>" not in html and "&lt;fig&gt;" in html and "0.1235" in html and 'src="x y.png"' in html


def test_a_page_with_a_broken_image_is_caught(tmp_path):
    (tmp_path / "a.txt").write_text("a")
    write_page(folder_page("t", figures=[("missing.png", "gone")], files=["a.txt", "b.txt"]), tmp_path / "index.html")
    problems = page_problems(tmp_path / "index.html")
    assert problems["broken_images"] == ["missing.png"] and problems["bad_links"] == ["missing.png", "b.txt"]


@pytest.mark.slow
def test_run_folder_page_loads_its_video_and_figure(tmp_path):
    from cli import main

    out = tmp_path / "run"
    assert main(["run", "left-turn", "--duration", "2", "--video", "--quiet", "--out", str(out)]) == 0
    problems = page_problems(out / "index.html")
    assert problems["title"] == "left-turn, filter on"
    assert [src for src, _ in problems["images"]] == ["range_angle.png"]
    assert [v[0] for v in problems["videos"]] == ["run.mp4"] and problems["videos"][0][3] == 1280
    assert problems["videos"][0][4] == pytest.approx(2.0, abs=0.3)
    assert not problems["broken_images"] and not problems["broken_videos"] and not problems["bad_links"]
    assert not problems["failed"]


def test_sweep_page_shows_its_tables_and_plots(tmp_path):
    import pyarrow as pa

    from twin.sweep.aggregate import write_summary
    from twin.viz.page import sweep_page

    rows = [{"status": "ok", "test": t, "kalman": t == "on", "found_again": i % 2 == 0, "lost_at_end": False,
             "bumped": False, "rms_range_error_m": 0.1 * i, "blind_s": 0.2 * i, "seed": i}
            for t in ("on", "off") for i in range(3)]
    write_summary(pa.Table.from_pylist(rows), ["test", "kalman"], tmp_path)
    (tmp_path / "results.csv").write_text("status\nok\n")
    write_page(sweep_page(tmp_path, "tiny"), tmp_path / "index.html")
    problems = page_problems(tmp_path / "index.html")
    assert problems["title"] == "sweep tiny"
    assert [src for src, _ in problems["images"]] == ["plots/test.png", "plots/kalman.png"]
    assert not problems["broken_images"] and not problems["bad_links"] and not problems["failed"]
    html = (tmp_path / "index.html").read_text()
    assert "<h3>by test</h3>" in html and "<td>on</td>" in html  # summary.md's tables, as HTML
