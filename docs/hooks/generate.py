"""MkDocs hooks: the pages the code can write, written from the code when the site is built.

A page asks for a generated block with a marker line, ``<!-- generated: KIND [NAME] -->``:
``params`` (every params table's fields, from their metadata), ``telemetry`` (the controller's
columns), ``cli`` (every command's options, from argparse), ``scenarios`` (the shipped ones) and
``bench NAME`` (the table that ``make bench`` writes to ``out/bench/NAME.md``). The root's
ARCHITECTURE.md and CHANGELOG.md and the models' READMEs are included as pages, their links
rewritten to the site's.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import importlib
import os
import posixpath
import re
import sys
from pathlib import Path
from typing import Any, Callable, Iterable

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

INCLUDED = {
    "architecture.md": "ARCHITECTURE.md",
    "changelog.md": "CHANGELOG.md",
    "models/follower.md": "models/follower/README.md",
    "models/leader.md": "models/leader/README.md",
    "models/arena.md": "models/arena/README.md",
}
"""Site page -> repository file included as it is (links rewritten)."""

BENCH_DIR = ROOT / "out" / "bench"
"""Where ``make bench`` writes its tables (``benchmarks/table.py``'s ``publish``)."""

MARKER = re.compile(r"^<!-- generated: (\w+)(?: ([\w-]+))? -->$", re.M)
LINK = re.compile(r"(?<!!)\[([^\]]+)\]\(([^)\s]+)\)")

# ---------------------------------------------------------------- included files


def site_link(target: str, source: str, page: str) -> str | None:
    """The site-relative link for a link ``target`` written in repository file ``source``, shown as ``page``.

    None when the target is a repository file that is not on the site.
    """
    path, _, anchor = target.partition("#")
    repo_path = posixpath.normpath(posixpath.join(posixpath.dirname(source), path)) if path else source
    by_source = {src: uri for uri, src in INCLUDED.items()}
    if repo_path in by_source:
        uri = by_source[repo_path]
    elif repo_path.startswith("docs/") and repo_path.endswith(".md"):
        uri = repo_path[len("docs/"):]
    else:
        return None
    rel = posixpath.relpath(uri, posixpath.dirname(page) or ".")
    return rel + (f"#{anchor}" if anchor else "")


def rewrite_links(text: str, source: str, page: str) -> str:
    """``text`` of ``source`` with its relative links pointing into the site; links to other files become code."""

    def one(match: re.Match[str]) -> str:
        label, target = match.group(1), match.group(2)
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            return match.group(0)
        link = site_link(target, source, page)
        if link is not None:
            return f"[{label}]({link})"
        repo_path = posixpath.normpath(posixpath.join(posixpath.dirname(source), target.partition("#")[0]))
        return label if label.strip("`") == repo_path else f"{label} (`{repo_path}`)"

    return LINK.sub(one, text)


def on_files(files: Any, config: Any) -> Any:
    """Add the repository's own Markdown files as pages."""
    from mkdocs.structure.files import File

    for uri, source in INCLUDED.items():
        text = (ROOT / source).read_text(encoding="utf-8")
        files.append(File.generated(config, uri, content=rewrite_links(text, source, uri)))
    return files


# ---------------------------------------------------------------- tables


def cell(value: Any) -> str:
    """A value as a table cell: code for names and numbers, pipes escaped."""
    if value is None or value == "":
        return ""
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, tuple):
        return ", ".join(cell(v) for v in value)
    text = str(value).replace("|", "\\|").replace("\n", " ")
    return f"`{text}`"


def prose(text: str | None) -> str:
    """A docstring as one table cell."""
    return " ".join((text or "").split()).replace("|", "\\|")


def markdown_table(head: Iterable[str], rows: Iterable[Iterable[str]]) -> str:
    """A Markdown table."""
    head = list(head)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def attribute_docs(module: str, cls: str) -> dict[str, str]:
    """The attribute docstrings of a dataclass's fields (read from the source by griffe)."""
    import griffe

    loaded = griffe.load(module, search_paths=[str(ROOT)], resolve_aliases=False)
    members = loaded[cls].members
    return {name: m.docstring.value for name, m in members.items() if m.docstring is not None}


def bound_text(metadata: dict[str, Any]) -> str:
    """The field's bound, choices or kind."""
    if "choices" in metadata:
        return " or ".join(f"`{c}`" for c in metadata["choices"])
    if metadata.get("flag"):
        return "true or false"
    if metadata.get("text") or metadata.get("words"):
        return "text"
    bound = metadata.get("bound")
    if isinstance(bound, tuple):
        return ", ".join(str(b) for b in bound)
    return str(bound) if bound is not None else ""


def unit_text(metadata: dict[str, Any]) -> str:
    """The field's unit (one per element for a vector)."""
    unit = metadata.get("unit", "")
    return ", ".join(unit) if isinstance(unit, tuple) else unit


def fields_table(cls: type, module: str, columns: dict[str, Callable[[str], Any]], table: str) -> str:
    """One row per field of dataclass ``cls``: its values under ``columns``, unit, bound, equation, meaning."""
    docs = attribute_docs(module, cls.__name__)
    rows = []
    for f in dataclasses.fields(cls):
        meta = dict(f.metadata)
        values = [cell(get(f.name)) for get in columns.values()]
        rows.append([f"`{table}.{f.name}`", *values, unit_text(meta), bound_text(meta), meta.get("eq", ""),
                     prose(docs.get(f.name))])
    return markdown_table(["field", *columns, "unit", "bound", "equation", "meaning"], rows)


def default_of(f: dataclasses.Field) -> Any:
    """A field's default (from its factory too); None when it has none."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return None


def defaults_column(cls: type) -> Callable[[str], Any]:
    """The field's default, by name."""
    defaults = {f.name: default_of(f) for f in dataclasses.fields(cls)}
    return lambda name: defaults[name]


def params_reference() -> str:
    """Every controller table with both presets, then the ``[car]`` and ``[twin]`` tables with their defaults."""
    from controller import params as params_module

    paper, flown = params_module.preset("paper"), params_module.preset("flown2019")
    parts = []
    for section in ("perception", "tracker", "motion", "steering"):
        cls = type(getattr(paper, section))
        columns = {"`paper`": lambda n, s=section: getattr(getattr(paper, s), n),
                   "`flown2019`": lambda n, s=section: getattr(getattr(flown, s), n)}
        parts.append(f"### `[{section}]`\n\n{prose(cls.__doc__)}\n\n"
                     + fields_table(cls, "controller.params", columns, section))
    for table, module, names in (("car", "controller.car.config", ("CarParams",)),
                                 ("twin", "twin.sim.chassis_params", ("ChassisParams",))):
        cls = owner_class(module, names)
        if cls is None:
            continue
        parts.append(f"### `[{table}]`\n\n{prose(cls.__doc__)} (`{module}.{cls.__name__}`)\n\n"
                     + fields_table(cls, module, {"default": defaults_column(cls)}, table))
    return "\n\n".join(parts)


def owner_class(module: str, names: tuple[str, ...]) -> type | None:
    """The first of ``names`` that ``module`` defines as a dataclass; None if the module is not there."""
    if module.startswith("twin."):  # MuJoCo binds its OpenGL backend at import: choose it first
        from twin.sim.gl import choose_backend

        choose_backend()
    try:
        loaded = importlib.import_module(module)
    except ImportError:
        return None
    for name in names:
        cls = getattr(loaded, name, None)
        if cls is not None and dataclasses.is_dataclass(cls):
            return cls
    return None


UNIT_SUFFIXES = (("_dps", "deg/s"), ("_deg", "deg"), ("_px", "px"), ("_pct", "%"), ("_m", "m"), ("_s", "s"))


def column_unit(name: str, kind: str) -> str:
    """The unit a column's name says (units are in the names), or its kind."""
    if kind == "bool":
        return "0/1"
    if kind == "str":
        return "text"
    if name.startswith("duty_") or name.endswith("_duty"):
        return "[0, 1]"
    if name.endswith("_rate"):
        return "m/s" if "range" in name else "deg/s"
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return ""


def telemetry_reference() -> str:
    """The controller's telemetry columns in file order, from ``controller.telemetry.TelemetryRecord``."""
    from controller import telemetry

    docs = attribute_docs("controller.telemetry", "TelemetryRecord")
    rows = []
    for f in dataclasses.fields(telemetry.TelemetryRecord):
        kind = f.type if isinstance(f.type, str) else f.type.__name__
        rows.append([f"`{f.name}`", kind, column_unit(f.name, kind), prose(docs.get(f.name))])
    return markdown_table(["column", "type", "unit", "meaning"], rows)


# ---------------------------------------------------------------- commands

CONSOLE_PARSERS = (("twin", "cli", ("parser",)), ("follower-car", "cli.car", ("build_parser", "parser", "_parser")),
                   ("follower-replay", "cli.replay", ("build_parser", "parser", "_parser")))
"""Each console script: its module and the names its parser function may have."""


def find_parser(module: str, names: tuple[str, ...]) -> argparse.ArgumentParser:
    """The parser built by the first of ``names`` in ``module``."""
    loaded = importlib.import_module(module)
    for name in names:
        if callable(getattr(loaded, name, None)):
            return getattr(loaded, name)()
    raise RuntimeError(f"{module}: no parser function ({', '.join(names)})")


def option_row(action: argparse.Action, parser: argparse.ArgumentParser) -> list[str]:
    """One option's row: its flags, its values, its default and its help."""
    flags = ", ".join(f"`{s}`" for s in action.option_strings) or f"`{action.dest}`"
    if action.choices is not None and not isinstance(action, argparse._SubParsersAction):
        values = " or ".join(f"`{c}`" for c in action.choices)
    elif action.nargs == 0:
        values = ""
    else:
        values = f"`{action.metavar or action.dest.upper()}`" if action.option_strings else ""
    default = action.default
    shown = "" if default in (None, False, argparse.SUPPRESS) or action.nargs == 0 or not action.option_strings \
        else cell(default)
    help_text = parser._get_formatter()._expand_help(action) if action.help else ""
    return [flags, values, shown, prose(help_text)]


def command_section(name: str, parser: argparse.ArgumentParser, level: int) -> list[str]:
    """A heading, the usage line and the options of ``parser``, then of each of its subcommands."""
    parser.prog = name
    usage = parser.format_usage().removeprefix("usage: ").strip()
    out = [f"{'#' * level} `{name}`", ""]
    if parser.description:
        out += [prose(parser.description), ""]
    out += ["```", " ".join(usage.split()), "```", ""]
    rows, subs = [], []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            subs += [(cmd, sub, helps.get(cmd)) for cmd, sub in action.choices.items()]
            continue
        rows.append(option_row(action, parser))
    if rows:
        out += [markdown_table(["option", "value", "default", "meaning"], rows), ""]
    for cmd, sub, help_text in subs:
        if help_text and not sub.description:
            sub.description = help_text
        out += command_section(f"{name} {cmd}", sub, min(level + 1, 4))
    return out


def cli_reference() -> str:
    """Every console script's commands and options, from their argparse parsers."""
    os.environ.setdefault("COLUMNS", "100")
    out: list[str] = []
    for script, module, names in CONSOLE_PARSERS:
        out += command_section(script, find_parser(module, names), 3)
    return "\n".join(out)


# ---------------------------------------------------------------- bench tables


def bench_table(name: str) -> str:
    """The table ``make bench`` wrote for bench ``name``, or a note of the command that writes it."""
    path = BENCH_DIR / f"{name}.md"
    if not path.is_file():
        return (f"!!! note \"Not measured on the machine that built this site\"\n"
                f"    `make bench` writes this table to `out/bench/{name}.md`; build the site again after it.")
    groups: list[tuple[bool, list[str]]] = []  # runs of Markdown table lines and of other lines
    for line in path.read_text(encoding="utf-8").rstrip().splitlines():
        is_table = line.startswith("|")
        if groups and groups[-1][0] == is_table:
            groups[-1][1].append(line)
        else:
            groups.append((is_table, [line]))
    blocks = []
    for is_table, lines in groups:
        body = [line for line in lines if line.strip()] if not is_table else lines
        if is_table or len(body) == 1:
            blocks.append("\n".join(body))
        elif body:  # a table laid out in spaces: keep it as printed
            blocks.append("```\n" + "\n".join(body) + "\n```")
    written = datetime.datetime.fromtimestamp(path.stat().st_mtime).strftime("%Y-%m-%d %H:%M")
    blocks.append(f"*`out/bench/{name}.md`, written {written} by `make bench` (`python -m benchmarks.{name}`).*")
    return "\n\n".join(blocks)


def scenarios_reference() -> str:
    """The shipped scenarios (what ``twin list`` lists on a fresh install), from ``twin.scenario.catalog``."""
    from twin.scenario.catalog import INVENTED
    from twin.scenario.scenario_files import SCENARIO_DIR, folder_scenarios

    files, problems = folder_scenarios(SCENARIO_DIR)
    if problems:
        raise ValueError("; ".join(problems))
    shipped = {**INVENTED, **{s.name: s for s in files}}
    rows = [[f"`{name}`", f"{s.duration_s:g} s", prose(s.description), prose(s.source) or "invented"]
            for name, s in shipped.items()]
    return markdown_table(["scenario", "duration", "what happens", "from"], rows)


GENERATORS: dict[str, Callable[..., str]] = {
    "scenarios": scenarios_reference,
    "params": params_reference,
    "telemetry": telemetry_reference,
    "cli": cli_reference,
    "bench": bench_table,
}


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Replace each marker line with the block the code generates."""

    def one(match: re.Match[str]) -> str:
        kind, name = match.group(1), match.group(2)
        if kind not in GENERATORS:
            raise ValueError(f"{page.file.src_uri}: unknown generated block {kind!r}")
        return GENERATORS[kind](name) if name else GENERATORS[kind]()

    return MARKER.sub(one, markdown)
