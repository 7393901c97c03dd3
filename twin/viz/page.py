"""``index.html``: one page per run folder, sweep and re-enactment, with the video, the figures, the
summary and the parameters, every link relative, so the folder can be zipped and shared.

Pages are plain HTML5 with an inline style sheet: no script, no file from outside the folder.
The sweep's and the report's Markdown (written by this project) is turned into HTML by
``markdown_html``, which knows the few forms those files use.
"""
from __future__ import annotations

import html
import json
import re
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

PAGE_NAME = "index.html"

STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 0 auto; max-width: 1300px; padding: 0 16px 40px; color: #222; }
h1 { font-size: 1.5em; margin: 18px 0 4px; } h2 { font-size: 1.2em; margin-top: 28px; border-bottom: 1px solid #ddd; }
video, img { max-width: 100%; height: auto; display: block; margin: 8px 0; }
table { border-collapse: collapse; margin: 8px 0; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } pre { background: #f6f6f6; padding: 10px; overflow-x: auto; font-size: 0.85em; }
.files a { margin-right: 14px; } figcaption { color: #555; font-size: 0.9em; }
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _href(name: str) -> str:
    """A relative link to ``name`` (a path inside the folder, '/'-separated)."""
    return "/".join(_e(part) for part in name.split("/"))


class Page:
    """An HTML page built part by part."""

    def __init__(self, title: str, intro: str = "") -> None:
        self.title = title
        self.parts: list[str] = [f"<h1>{_e(title)}</h1>"] + ([f"<p>{_e(intro)}</p>"] if intro else [])

    def heading(self, text: str) -> "Page":
        self.parts.append(f"<h2>{_e(text)}</h2>")
        return self

    def video(self, name: str, caption: str) -> "Page":
        self.parts.append(f'<figure><video src="{_href(name)}" controls muted playsinline preload="metadata"></video>'
                          f"<figcaption>{_e(caption)}</figcaption></figure>")
        return self

    def figure(self, name: str, caption: str) -> "Page":
        self.parts.append(f'<figure><a href="{_href(name)}"><img src="{_href(name)}" alt="{_e(caption)}"></a>'
                          f"<figcaption>{_e(caption)}</figcaption></figure>")
        return self

    def table(self, rows: Iterable[tuple[str, Any]]) -> "Page":
        body = "".join(f"<tr><th>{_e(key)}</th><td>{_e(_cell(value))}</td></tr>" for key, value in rows)
        self.parts.append(f"<table>{body}</table>")
        return self

    def pre(self, text: str) -> "Page":
        self.parts.append(f"<pre>{_e(text)}</pre>")
        return self

    def raw(self, fragment: str) -> "Page":
        """An HTML fragment this module made (``markdown_html``)."""
        self.parts.append(fragment)
        return self

    def files(self, names: Sequence[str]) -> "Page":
        links = " ".join(f'<a href="{_href(n)}">{_e(n)}</a>' for n in names)
        self.parts.append(f'<p class="files">{links}</p>')
        return self

    def html(self) -> str:
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
                f"<title>{_e(self.title)}</title>"
                f"<style>{STYLE}</style></head><body>\n" + "\n".join(self.parts) + "\n</body></html>\n")


def _cell(value: Any) -> str:
    """A summary value as text: numbers to 4 significant digits, lists and tables as JSON."""
    if isinstance(value, bool) or value is None:
        return {True: "yes", False: "no", None: "-"}[value]
    if isinstance(value, float):
        return format(value, ".4g")
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


_INLINE = (
    (re.compile(r"!\[([^\]]*)\]\(([^)\s]+)\)"), r'<img src="\2" alt="\1">'),
    (re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)"), r'<a href="\2">\1</a>'),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
)


def _inline(text: str) -> str:
    out = _e(text)
    for pattern, replacement in _INLINE:
        out = pattern.sub(replacement, out)
    return out


def markdown_html(text: str) -> str:
    """The Markdown this project writes (headings, paragraphs, ``-`` lists, ``|`` tables, images, links,
    bold, code) as HTML; a heading's level moves down one (the page has its own h1)."""
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].rstrip()
        if not line.strip():
            i += 1
        elif line.startswith("#"):
            level = min(6, len(line) - len(line.lstrip("#")) + 1)
            out.append(f"<h{level}>{_inline(line.lstrip('#').strip())}</h{level}>")
            i += 1
        elif line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            body = [r for r in rows[1:] if not all(set(c) <= set("-: ") for c in r)]
            head = "".join(f"<th>{_inline(c)}</th>" for c in rows[0])
            cells = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
            out.append(f"<table><tr>{head}</tr>{cells}</table>")
        elif line.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(f"<li>{_inline(lines[i][2:].strip())}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].startswith(("#", "|", "- ")):
                para.append(lines[i].strip())
                i += 1
            out.append(f"<p>{_inline(' '.join(para))}</p>")
    return "\n".join(out)


def write_page(page: Page, path: Path) -> Path:
    """Write ``page`` to ``path`` (UTF-8)."""
    path.write_text(page.html(), encoding="utf-8")
    return path


# ---------------------------------------------------------------- the pages

Captioned = tuple[str, str]
"""(file name inside the folder, caption)."""


def folder_page(title: str, intro: str = "", *, video: Optional[Captioned] = None, figures: Sequence[Captioned] = (),
                tables: Sequence[tuple[str, Iterable[tuple[str, Any]]]] = (), markdown: Sequence[str] = (),
                texts: Sequence[tuple[str, str]] = (), files: Sequence[str] = ()) -> Page:
    """A folder's page: its video, figures, (heading, rows) tables, Markdown texts, (heading, text)
    preformatted texts (e.g. a params file), then links to its ``files``."""
    page = Page(title, intro)
    if video is not None:
        page.heading("Video").video(*video)
    if figures:
        page.heading("Figures")
        for name, caption in figures:
            page.figure(name, caption)
    for heading, rows in tables:
        page.heading(heading).table(rows)
    for text in markdown:
        page.raw(markdown_html(text))
    for heading, text in texts:
        page.heading(heading).pre(text)
    if files:
        page.heading("Files").files(files)
    return page


RUN_VIDEO_CAPTION = "left: the floor from above (the twin's truth); right: the car's camera, its mask and the log"
RANGE_ANGLE_CAPTION = "range and angle against time, as in the report's Fig. 5"


def run_title(summary: Mapping[str, Any]) -> str:
    """``SCENARIO, filter on|off`` of a run's summary."""
    kalman = summary.get("kalman")
    return f"{summary.get('scenario', 'run')}" + ("" if kalman is None else f", filter {'on' if kalman else 'off'}")


def run_page(summary: Mapping[str, Any], params_text: str, *, video: Optional[str], figure: Optional[str],
             files: Sequence[str]) -> Page:
    """A twin run's folder: its video, its range-angle figure, its summary and its parameters."""
    intro = (f"seed {summary.get('seed', '-')}, {summary.get('duration_s', '-')} s simulated, camera "
             f"{summary.get('camera_hz', '-')} Hz, preset {summary.get('preset', '-')}")
    return folder_page(run_title(summary), intro, video=(video, RUN_VIDEO_CAPTION) if video else None,
                       figures=[(figure, RANGE_ANGLE_CAPTION)] if figure else [],
                       tables=[("Summary (summary.json)", [(k, v) for k, v in summary.items()])],
                       texts=[("Parameters (params.toml)", params_text)], files=files)


SWEEP_MARKDOWN = ("summary.md", "claims.md")
SWEEP_FILES = ("results.csv", "results.parquet", "summary.csv", "summary.md", "claims.md")


def sweep_page(out_dir: Path, name: str) -> Page:
    """A sweep's folder: its summary tables and plots, its claims, links to its results."""
    texts = [(out_dir / f).read_text(encoding="utf-8") for f in SWEEP_MARKDOWN if (out_dir / f).is_file()]
    return folder_page(f"sweep {name}", markdown=texts, files=[f for f in SWEEP_FILES if (out_dir / f).is_file()])
