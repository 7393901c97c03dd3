"""The documentation: the site builds in strict mode, and the README stays a short guide whose links resolve."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_LINES = 250
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The site, built once with ``mkdocs build --strict`` (a broken link or reference fails it)."""
    out = tmp_path_factory.mktemp("site")
    mkdocs = Path(sys.executable).with_name("mkdocs")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    done = subprocess.run([str(mkdocs), "build", "--strict", "-d", str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return out


def test_readme_is_short() -> None:
    assert len(README.read_text(encoding="utf-8").splitlines()) <= README_MAX_LINES


def test_readme_links_resolve() -> None:
    text = README.read_text(encoding="utf-8")
    relative = [t for t in LINK.findall(text) if not re.match(r"^[a-z]+:", t) and not t.startswith("#")]
    assert relative, "the README links into the docs"
    missing = [t for t in relative if not (ROOT / t.partition("#")[0]).exists()]
    assert not missing


def test_generated_pages_hold_the_codes_answers(site: Path) -> None:
    from controller.params import preset
    from controller.telemetry import COLUMNS

    formats = (site / "formats" / "index.html").read_text(encoding="utf-8")
    assert all(f"<code>{column}</code>" in formats for column in COLUMNS)
    parameters = (site / "parameters" / "index.html").read_text(encoding="utf-8")
    assert f"<code>{preset('flown2019').steering.steer_gain}</code>" in parameters
    assert "<code>steering.desired_range_m</code>" in parameters
    cli = (site / "cli" / "index.html").read_text(encoding="utf-8")
    assert all(f"<code>{name}</code>" in cli for name in ("twin run", "follower-car run", "follower-replay"))
    assert "<code>--overhead-factor</code>" in cli
    scenarios = (site / "scenarios" / "index.html").read_text(encoding="utf-8")
    from twin.scenario.catalog import INVENTED

    assert all(f"<code>{name}</code>" in scenarios for name in (*INVENTED, "left-turn-2019"))
    for page in site.rglob("*.html"):
        assert "<!-- generated:" not in page.read_text(encoding="utf-8"), page


def test_api_page_renders_docstrings(site: Path) -> None:
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    assert 'id="controller.follower.Follower"' in api
    assert 'id="twin.run"' in api
