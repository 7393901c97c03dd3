"""The one TOML reader (a file into validated objects, errors that name the file) and the one writer."""
from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, TypeVar

from controller.regularfile import open_regular

T = TypeVar("T")

MAX_TOML_BYTES = 1 << 20
"""A params or measurements file is a few kB; anything above 1 MiB is refused unread."""
BRIEF_CHARS = 80
"""A value quoted in an error message is cut to this many characters."""


def brief(value: Any) -> str:
    """``repr(value)`` cut to ``BRIEF_CHARS`` characters, so that a huge value gives a short error.

    >>> brief("x" * 1000)
    "'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx... (1002 chars)"
    >>> brief(2 ** 5000)
    'an integer of 5001 bits'
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** BRIEF_CHARS:
        return f"an integer of {value.bit_length()} bits"
    text = repr(value)
    return text if len(text) <= BRIEF_CHARS else f"{text[:BRIEF_CHARS]}... ({len(text)} chars)"


def read_text_file(path: Path, what: str, limit_bytes: int = MAX_TOML_BYTES, *, expected: str = "a TOML file") -> str:
    """The UTF-8 text (a leading byte-order mark dropped) of the regular file ``path``.

    Any problem is a ``ValueError`` starting with the path: a missing file, a folder, a FIFO,
    a device or other non-regular file (``controller.regularfile.open_regular``: refused before a
    byte is read), a file above ``limit_bytes`` (refused unread), text that is not UTF-8. A symlink is followed.
    """
    fd = open_regular(path, what=what, expected=expected)
    with os.fdopen(fd, "rb") as file:
        size = os.fstat(file.fileno()).st_size
        data = b"" if size > limit_bytes else file.read(size + 1)  # a buffer of the file's size, not the limit's
        if len(data) > size:  # its size is not its length (growing, or a /proc file): read on up to the limit
            data += file.read(limit_bytes + 1 - len(data))
    if size > limit_bytes or len(data) > limit_bytes:
        raise ValueError(f"{path}: larger than {limit_bytes} bytes, too large for a {what} file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not UTF-8 text ({err.reason} at byte {err.start}), expected {expected}") from None


def load_toml(path: str | Path, build: Callable[[dict[str, Any]], T], what: str) -> T:
    """``build(tables)`` of the TOML file at ``path``; any problem is a ``ValueError`` starting with the path.

    ``what`` names the kind of file in the message for a missing one ("params", "measurements").
    A UTF-8 byte-order mark is accepted; nesting too deep for the parser, an integer of more
    than 4300 digits or a number beyond a float's range give one line, never a traceback.
    """
    path = Path(path)
    text = read_text_file(path, what)
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ValueError(f"{path}: not valid TOML: nested too deeply") from None
    except ValueError as err:  # tomllib.TOMLDecodeError, or an integer too long to convert
        raise ValueError(f"{path}: not valid TOML: {_cut(str(err))}") from None
    return prefixed(path, lambda: build(data))


def prefixed(path: str | Path, build: Callable[[], T]) -> T:
    """``build()``, its errors one ``ValueError`` line starting with ``path`` (a value checked after the parse)."""
    try:
        return build()
    except (ValueError, TypeError, OverflowError) as err:
        raise ValueError(f"{path}: {_cut(str(err))}") from None
    except RecursionError:
        raise ValueError(f"{path}: nested too deeply") from None


def _cut(message: str, limit: int = 4 * BRIEF_CHARS) -> str:
    """``message`` cut to ``limit`` characters: the last guard against a huge value in an error."""
    return message if len(message) <= limit else message[:limit] + "..."


# ---------------------------------------------------------------- writing

_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}
"""TOML's short escapes in a basic string."""


def _escaped_char(char: str, quoted: bool) -> str:
    """One character of TOML text: a control character (U+0000-U+001F, U+007F) escaped, a lone surrogate
    (a file name's undecodable byte) as U+FFFD, in a ``quoted`` string also the quote and the backslash."""
    code = ord(char)
    if 0xD800 <= code <= 0xDFFF:
        return "\ufffd"
    if quoted and char in _ESCAPES:
        return _ESCAPES[char]
    if code < 0x20 and char != "\t" or code == 0x7F:
        return f"\\u{code:04X}"
    return char


def toml_comment(text: str) -> str:
    """``text`` as TOML comment lines (``# ...``), each ending in a newline; a comment may hold no control character."""
    return "".join("# " + "".join(_escaped_char(c, False) for c in line) + "\n" for line in text.splitlines())


def toml_value(value: Any) -> str:
    """One value as TOML: a bool, a string, a float (``repr``, so it reads back exactly), an integer or a list."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + "".join(_escaped_char(c, True) for c in value) + '"'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def dumps_tables(tables: Mapping[str, Mapping[str, Any]], header: Optional[str] = None,
                 top: Optional[Mapping[str, Any]] = None) -> str:
    """TOML text of ``{table: {key: value}}``, the tables a blank line apart; ``header`` as comment lines on top,
    then the ``top`` keys (``preset = ...``) before the first table.

    >>> print(dumps_tables({"car": {"watchdog_s": 0.4, "buttons_pull_up": False}}, "mine"), end="")
    # mine
    <BLANKLINE>
    [car]
    watchdog_s = 0.4
    buttons_pull_up = false
    """
    comment = toml_comment(header) + "\n" if header else ""
    blocks = ["".join([f"[{name}]\n", *(f"{k} = {toml_value(v)}\n" for k, v in values.items())])
              for name, values in tables.items()]
    keys = "".join(f"{k} = {toml_value(v)}\n" for k, v in (top or {}).items())
    return comment + (keys + "\n" if keys else "") + "\n".join(blocks)
