"""Reading a TOML file into validated objects, with errors that name the file."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Callable, TypeVar

T = TypeVar("T")


def load_toml(path: str | Path, build: Callable[[dict[str, Any]], T], what: str) -> T:
    """``build(tables)`` of the TOML file at ``path``; any problem is a ``ValueError`` starting with the path.

    ``what`` names the kind of file in the message for a missing one ("params", "measurements").
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a directory, expected a TOML file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not valid TOML: {err}") from None
    try:
        return build(data)
    except (ValueError, TypeError) as err:
        raise ValueError(f"{path}: {err}") from None
