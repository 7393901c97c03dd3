"""The web viewer in a real browser: ``twin run --view`` and ``twin view`` opened in headless Chromium.

Chromium is Debian's (``scripts/ensure-chromium.sh``), driven by playwright; it renders the
scene with WebGL on SwiftShader. The page is checked as a person would: the scene is not blank,
the follower's gold deck and the truck's red body are in it, and it moves.
"""
from __future__ import annotations

import io
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from twin.viz.viewer_panels import PANEL_WIDTH_PX

REPO = Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]
VIEWPORT = {"width": 1024, "height": 640}
SCENE_TIMEOUT_S = 150.0
FOLLOWER_HUE_DEG = (36.0, 52.0)
"""The follower's deck and motors (rgba 0.9 0.75 0.2, 0.95 0.8 0.1: hue 43-47 deg), lit."""
TRUCK_HUE_DEG = (-12.0, 8.0)
"""The truck's body (rgba 0.55 0.04 0.05: hue 359 deg), lit."""
SLOW = "0.1"
"""Times real time for the runs watched: SwiftShader takes 10-20 s to the first picture on a busy 2-core machine
and 3-9 s a screenshot, and both pictures must be taken while the run is still going."""
MIN_PIXELS = 200
"""Of each car's colour in the scene (each car covers a few thousand pixels at 1024x640)."""

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def browser():
    executable = shutil.which("chromium")
    if executable is None:
        pytest.skip("no chromium on PATH: install Debian's package `chromium` (scripts/ensure-chromium.sh)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


class Twin:
    """A ``twin`` command in a child process; its stdout read line by line."""

    def __init__(self, *args: str) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([sys.executable, "-m", "cli", *args], cwd=REPO, env=env, text=True,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def url(self, timeout_s: float = 120.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.lines:
                if line.startswith("viewer: open "):
                    return line.split()[2]
            assert self.proc.poll() is None, "\n".join(self.lines)
            time.sleep(0.1)
        raise AssertionError("no viewer URL printed:\n" + "\n".join(self.lines))

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(60)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


def scene_pixels(page) -> Image.Image:
    """The screenshot's scene, left of the panel and above the status bar."""
    shot = Image.open(io.BytesIO(page.screenshot())).convert("RGB")
    return shot.crop((0, 0, shot.width - PANEL_WIDTH_PX - 20, shot.height - 40))


def hue_pixels(picture, hue_deg: tuple[float, float]) -> int:
    """Pixels of a saturated, lit colour whose hue is in ``hue_deg`` (negative: below 360)."""
    hsv = np.asarray(picture.convert("HSV"), float)
    hue = hsv[..., 0] * 360.0 / 256.0
    hue = np.where(hue > 180.0, hue - 360.0, hue)
    saturated = (hsv[..., 1] > 0.6 * 255) & (hsv[..., 2] > 0.2 * 255)
    return int(np.count_nonzero(saturated & (hue >= hue_deg[0]) & (hue <= hue_deg[1])))


def wait_for_scene(page, url: str):
    """Open ``url`` and wait until the scene shows both cars: (the picture, seconds it took)."""
    start = time.monotonic()
    while True:
        try:
            page.goto(url)
            break
        except Exception:  # the server is still starting
            assert time.monotonic() - start < 60, f"{url} never answered"
            time.sleep(0.5)
    while time.monotonic() - start < SCENE_TIMEOUT_S:
        picture = scene_pixels(page)
        if np.asarray(picture).std() > 10 and hue_pixels(picture, FOLLOWER_HUE_DEG) >= MIN_PIXELS \
                and hue_pixels(picture, TRUCK_HUE_DEG) >= MIN_PIXELS:
            return picture, time.monotonic() - start
        time.sleep(0.5)
    raise AssertionError(f"the scene with both cars never showed in {SCENE_TIMEOUT_S:g} s")


def assert_moves(page, first, twin: Twin) -> None:
    """A second picture a second later: more than 1 % of the scene changed, while the command still runs."""
    time.sleep(1.0)
    second = scene_pixels(page)
    assert twin.proc.poll() is None, "the run ended before the second picture"
    changed = np.abs(np.asarray(first, int) - np.asarray(second, int)).max(axis=2) > 30
    assert changed.mean() > 0.01, f"only {100 * changed.mean():.2f} % of the scene changed"


def test_run_view_streams_the_closed_loop(browser, tmp_path):
    out = tmp_path / "run"
    twin = Twin("run", "circle", "--view", "--duration", "3", "--speed", SLOW, "--port", "0",
                "--connect-timeout", "120", "--out", str(out), "--quiet")
    try:
        page = browser.new_page(viewport=VIEWPORT)
        first, _ = wait_for_scene(page, twin.url())
        assert_moves(page, first, twin)
        page.close()
        assert twin.proc.wait(120) == 0, "\n".join(twin.lines)
    finally:
        twin.stop()
    assert (out / "telemetry.csv").is_file() and (out / "summary.json").is_file()
    assert not (out / "INCOMPLETE").exists()


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> Path:
    from twin.run import RunConfig
    from twin.scenario.catalog import get_scenario
    from twin.viz.run_outputs import run_and_write

    out = tmp_path_factory.mktemp("recorded")
    run_and_write(RunConfig(get_scenario("circle"), duration_s=5.0, save_frames=True), out, plot=False)
    return out


def test_view_plays_a_recorded_run(browser, recorded_run):
    twin = Twin("view", str(recorded_run), "--port", "0", "--connect-timeout", "120", "--speed", SLOW)
    try:
        page = browser.new_page(viewport=VIEWPORT)
        first, _ = wait_for_scene(page, twin.url())
        assert_moves(page, first, twin)
        page.close()
    finally:
        assert twin.stop() == 0, "\n".join(twin.lines)
