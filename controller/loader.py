"""A controller by name: ``module:factory`` or ``path/to/file.py:factory``, the same on the twin and on the car.

The factory is called with the run's ``Params`` when it takes one argument, else with none
(``controller.follower:Follower`` is the built-in). What it returns must have ``step``.
Every failure is a ``ControllerLoadError`` (a ``ValueError``) of one line that names the spec.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Optional

from controller.interface import Controller
from controller.params import Params
from controller.safety_layer import error_line

BUILT_IN = "controller.follower:Follower"
"""The report's controller (Eq. 9-21), what every command runs without ``--controller``."""


class ControllerLoadError(ValueError):
    """The controller named cannot be built: one line that says which and why."""


@dataclass(frozen=True)
class ControllerSpec:
    """Where a controller comes from: the spec as given, its source file and that file's SHA-256."""

    spec: str
    """``module:factory`` or ``path/to/file.py:factory`` (a path made absolute)."""
    source_file: Optional[str]
    sha256: Optional[str]

    @property
    def factory_name(self) -> str:
        return self.spec.rpartition(":")[2]

    def summary(self) -> dict[str, Optional[str]]:
        """The run folder's record of it (summary.json)."""
        return {"controller": self.spec, "controller_file": self.source_file, "controller_sha256": self.sha256}


def _split(text: str) -> tuple[str, str]:
    where, colon, name = text.strip().rpartition(":")
    if not colon or not where or not name.isidentifier():
        raise ControllerLoadError(f"controller {text!r}: expected module:factory or path/to/file.py:factory")
    return where, name


def _is_path(where: str) -> bool:
    return where.endswith(".py") or "/" in where or "\\" in where


def resolve(text: str) -> ControllerSpec:
    """``text`` checked, its file found (a path made absolute, from the working directory) and hashed."""
    if not isinstance(text, str):
        raise ControllerLoadError(f"controller {text!r}: expected a string module:factory or file.py:factory")
    where, name = _split(text)
    if _is_path(where):
        path = Path(where).expanduser().resolve()
        if not path.is_file():
            raise ControllerLoadError(f"controller {text}: no such file {path}")
        return ControllerSpec(f"{path}:{name}", str(path), _sha256(path, text))
    origin = _module_file(where, text)
    return ControllerSpec(f"{where}:{name}", origin, None if origin is None else _sha256(Path(origin), text))


def _module_file(module: str, text: str) -> Optional[str]:
    try:
        found = importlib.util.find_spec(module)
    except (ImportError, ValueError) as err:
        raise ControllerLoadError(f"controller {text}: cannot import {module}: {error_line(err)}") from None
    if found is None:
        raise ControllerLoadError(f"controller {text}: no module named {module!r}")
    return found.origin if found.has_location else None


def _sha256(path: Path, text: str) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as err:
        raise ControllerLoadError(f"controller {text}: cannot read {path}: {err.strerror or err}") from None


def _import(spec: ControllerSpec) -> ModuleType:
    where = spec.spec.rpartition(":")[0]
    try:
        if not _is_path(where):
            return importlib.import_module(where)
        path = Path(where)
        name = f"_controller_{path.stem}_{(spec.sha256 or '')[:12]}"
        found = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(found)
        sys.modules[name] = module  # dataclasses and pickling look their module up here
        try:
            found.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
        return module
    except SyntaxError as err:
        raise ControllerLoadError(f"controller {spec.spec}: {Path(err.filename or where).name}:{err.lineno}: "
                                  f"SyntaxError: {err.msg}") from None
    except (Exception, SystemExit) as err:  # noqa: BLE001 (a broken file is one line, not a traceback)
        raise ControllerLoadError(f"controller {spec.spec}: importing it raised {error_line(err)}") from None


def factory(spec: ControllerSpec) -> Callable[..., Any]:
    """The factory the spec names, imported (a file: executed afresh)."""
    found = getattr(_import(spec), spec.factory_name, None)
    if not callable(found):
        where = spec.spec.rpartition(":")[0]
        raise ControllerLoadError(f"controller {spec.spec}: {where} has no callable {spec.factory_name!r}")
    return found


def build(spec: ControllerSpec, params: Params) -> Controller:
    """The controller the spec's factory makes: ``factory(params)``, or ``factory()`` when it takes no argument."""
    make = factory(spec)
    try:
        signature = inspect.signature(make)
    except (TypeError, ValueError):
        signature = None
    args: tuple[Any, ...] = ()
    if signature is not None:
        try:
            signature.bind(params)
            args = (params,)
        except TypeError:
            try:
                signature.bind()
            except TypeError:
                raise ControllerLoadError(f"controller {spec.spec}: the factory must take no argument or "
                                          f"one (the params), not {signature}") from None
    try:
        made = make(*args)
    except (Exception, SystemExit) as err:  # noqa: BLE001
        raise ControllerLoadError(f"controller {spec.spec}: the factory raised {error_line(err)}") from None
    reset = getattr(made, "reset", None)
    if not callable(getattr(made, "step", None)) or not (reset is None or callable(reset)):
        raise ControllerLoadError(f"controller {spec.spec}: the factory returned a {type(made).__name__}, "
                                  "not a controller with step(frame, t_s) (and reset())")
    return made


def load(text: str, params: Params) -> tuple[Controller, ControllerSpec]:
    """``resolve`` then ``build``: the controller ``text`` names, and where it came from."""
    spec = resolve(text)
    return build(spec, params), spec
