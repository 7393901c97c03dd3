"""The config toolkit: fields that carry their unit, bound and equation, and one loop that checks them.

Every frozen dataclass of constants (the controller's stages, the car's ``[car]`` table, the twin's
``[twin]`` table, the calibration's measurements) declares each field with one of ``number``,
``integer``, ``numbers4``, ``words``, ``flag`` or ``choice``; the field's ``metadata`` holds its
``unit``, its physical ``bound`` and the report's ``eq`` (equation or section). ``check_fields``
checks an instance against that metadata, ``replace_from_table`` and ``from_table`` build one from
a TOML table; every error is one ``ValueError`` naming ``table.field``.

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Lamp:
...     power_w: float = number(5.0, "W", 0, 100, "Section III", low_open=True)
>>> check_fields(Lamp(power_w=0.0), "lamp")
Traceback (most recent call last):
ValueError: lamp.power_w: must be in (0, 100], got 0.0
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping, TypeVar

from controller.tomlfile import brief

T = TypeVar("T")

REQUIRED: Any = dataclasses.MISSING
"""The ``default`` of a field that has none: a model or a file must give its value."""


@dataclass(frozen=True)
class Bound:
    """A closed or half-open interval of physically meaningful values."""

    low: float
    high: float
    low_open: bool = False
    high_open: bool = False

    def __contains__(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def __str__(self) -> str:
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"


def number(default: Any, unit: str, low: float, high: float, eq: str, *, low_open: bool = False,
           high_open: bool = False) -> Any:
    """A float field in [low, high] (or half-open) with its unit and the report's equation; a None default: optional."""
    return field(default=default, metadata={"unit": unit, "bound": Bound(low, high, low_open, high_open), "eq": eq,
                                            "optional": default is None})


def numbers4(default: tuple[float, ...], units: tuple[str, ...], bounds: tuple[Bound, ...], eq: str) -> Any:
    """A field of four floats (a state or a diagonal), each with its unit and bound."""
    return field(default=default, metadata={"unit": units, "bound": bounds, "eq": eq})


def integer(default: int, unit: str, low: int, high: int, eq: str) -> Any:
    """An integer field in [low, high] (a pin number, a pixel count)."""
    return field(default=default, metadata={"unit": unit, "bound": Bound(low, high), "eq": eq, "integer": True})


def words(default: tuple[str, ...], eq: str) -> Any:
    """A field of one or more non-empty strings (a command line)."""
    return field(default=default, metadata={"eq": eq, "words": True})


def flag(default: Any, eq: str) -> Any:
    """A true/false field."""
    return field(default=default, metadata={"eq": eq, "flag": True})


def choice(default: str, choices: tuple[str, ...], eq: str) -> Any:
    """A field holding one of a few names."""
    return field(default=default, metadata={"eq": eq, "choices": choices})


# ---------------------------------------------------------------- the one checking loop

def check_number(name: str, value: Any, bound: Bound) -> None:
    """``ValueError`` naming ``name`` unless ``value`` is a real number (not a bool) within ``bound``.

    Integers of any size compare exactly, so a 400-digit one is out of bounds, not an overflow.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name}: expected a number, got {brief(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if value not in bound:
        raise ValueError(f"{name}: must be in {bound}, got {brief(value)}")


def check_field(name: str, value: Any, metadata: Mapping[str, Any]) -> None:
    """``ValueError`` naming ``name`` unless ``value`` fits the field's ``metadata``.

    The metadata of ``number``, ``integer``, ``numbers4``, ``words``, ``flag`` and ``choice``: a
    ``bound`` (a tuple of bounds for a vector), ``words``, ``flag`` or ``choices``; an ``optional``
    number may be None.
    """
    if "choices" in metadata:
        if value not in metadata["choices"]:
            raise ValueError(f"{name}: must be one of {list(metadata['choices'])}, got {brief(value)}")
    elif metadata.get("flag"):
        if not isinstance(value, bool):
            raise ValueError(f"{name}: expected true or false, got {brief(value)}")
    elif metadata.get("words"):
        if not isinstance(value, tuple) or not value or not all(isinstance(w, str) and w for w in value):
            raise ValueError(f"{name}: expected a non-empty list of non-empty strings, got {brief(value)}")
    elif metadata.get("integer") and (isinstance(value, bool) or not isinstance(value, int)):
        raise ValueError(f"{name}: expected an integer, got {brief(value)}")
    elif isinstance(metadata["bound"], tuple):
        bounds = metadata["bound"]
        if not isinstance(value, tuple) or len(value) != len(bounds):
            raise ValueError(f"{name}: expected {len(bounds)} numbers, got {brief(value)}")
        for i, (v, b) in enumerate(zip(value, bounds)):
            check_number(f"{name}[{i}]", v, b)
    elif value is not None or not metadata.get("optional"):
        check_number(name, value, metadata["bound"])


def check_fields(instance: Any, section: str) -> None:
    """Check every field of the dataclass ``instance`` against its metadata; errors name ``section.field``."""
    for f in fields(instance):
        check_field(f"{section}.{f.name}", getattr(instance, f.name), f.metadata)


# ---------------------------------------------------------------- from a TOML table

def _checked_table(cls: type, section: str, values: Any) -> dict[str, Any]:
    """``values`` (a TOML table) with lists as tuples; ``ValueError`` for a non-table or a key ``cls`` lacks."""
    if not isinstance(values, dict):
        raise ValueError(f"{section}: expected a table of values, got {brief(values)}")
    known = [f.name for f in fields(cls)]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"{section}.{unknown[0]}: unknown key; {section} has {sorted(known)}")
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}


def replace_from_table(instance: T, section: str, values: Any) -> T:
    """``instance`` (a frozen dataclass) with the fields of a TOML table replaced; lists become tuples.

    Unknown keys raise ``ValueError`` naming ``section.key``.
    """
    return dataclasses.replace(instance, **_checked_table(type(instance), section, values))


def from_table(cls: type[T], section: str, values: Any) -> T:
    """A ``cls`` from a TOML table that gives every field; each value checked against its metadata.

    A missing field or an unknown key raises ``ValueError`` naming ``section.field``; a number field's
    integer becomes a float.
    """
    values = _checked_table(cls, section, values)
    built = {}
    for f in fields(cls):
        if f.name not in values:
            raise ValueError(f"{section}.{f.name}: missing")
        check_field(f"{section}.{f.name}", values[f.name], f.metadata)
        plain_number = "bound" in f.metadata and not f.metadata.get("integer") and not isinstance(values[f.name], tuple)
        built[f.name] = float(values[f.name]) if plain_number and values[f.name] is not None else values[f.name]
    return cls(**built)
