"""Opening a folder's index.html in Debian's Chromium (``scripts/ensure-chromium.sh``) through playwright, for the
page tests: what loaded and what did not."""
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

CHROMIUM_ARGS = ["--no-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run"]


def page_problems(index: Path) -> dict:
    """Open ``index`` in Chromium: the images that did not load, the videos with no metadata or an error,
    the links that leave the folder or point at nothing."""
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("no Chromium: install the Debian package `chromium` (scripts/ensure-chromium.sh)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page()
            failed = []
            page.on("requestfailed", lambda request: failed.append(request.url))
            page.goto(index.as_uri())
            page.wait_for_load_state("load")
            page.wait_for_function(
                "() => [...document.querySelectorAll('video')].every(v => v.readyState >= 1 || v.error)",
                timeout=20_000)
            found = page.evaluate("""() => ({
                title: document.title,
                images: [...document.images].map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0]),
                videos: [...document.querySelectorAll('video')].map(
                    v => [v.getAttribute('src'), v.readyState, !!v.error, v.videoWidth, v.duration]),
                links: [...document.querySelectorAll('a')].map(a => [a.getAttribute('href'), a.href]),
            })""")
        finally:
            browser.close()
    folder = index.parent.resolve()
    bad_links = [href for href, url in found["links"]
                 if href.startswith(("/", "http:", "https:", "file:")) or not Path(unquote(urlparse(url).path)).exists()
                 or folder not in Path(unquote(urlparse(url).path)).resolve().parents]
    return {"title": found["title"], "images": found["images"], "videos": found["videos"], "failed": failed,
            "broken_images": [src for src, ok in found["images"] if not ok],
            "broken_videos": [src for src, ready, error, width, _ in found["videos"]
                              if error or ready < 1 or width == 0],
            "bad_links": bad_links}
