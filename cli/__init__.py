"""The ``twin`` command, above every package: it parses, calls one handler, prints.

    twin run circle --out out/circle --video
    twin list
    twin --help

Each command group is one module here with ``add_commands(subparsers)``, listed in
``COMMAND_MODULES`` (a new group adds its line there). Those modules import only argparse
and the like at their top, so ``twin --help`` and ``twin list`` load neither MuJoCo nor
dm_control; a handler imports what it needs. A command that needs MuJoCo (all but those
that set ``needs_mujoco=False``) gets it loaded first, so a broken ``MUJOCO_GL`` is one line.

Errors a user can cause end with one line on stderr and exit code 2, never a traceback;
Ctrl-C ends with one line and exit code 130, the run folder's partial files removed.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Optional, Sequence

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT, what a shell reports for a command stopped by Ctrl-C."""
COMMAND_MODULES = ("cli.run", "cli.view", "cli.drive", "cli.sweep", "cli.fit", "cli.runs", "cli.overhead")
"""Modules with ``add_commands(subparsers)``, one per command group, in the order ``twin --help`` lists them."""


def parser() -> argparse.ArgumentParser:
    """The ``twin`` parser with every package's commands."""
    top = argparse.ArgumentParser(prog="twin", description="MuJoCo digital twin of the 2019 follower car.")
    commands = top.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_commands(commands)
    return top


def load_mujoco() -> None:
    """Pick the OpenGL backend, then import MuJoCo; a backend that fails at import is ``NoGLBackend``."""
    from twin.sim.gl import NoGLBackend, choose_backend

    choose_backend()
    try:
        import mujoco  # noqa: F401  (the import is the check)
    except Exception as err:  # MuJoCo raises AttributeError/ImportError/RuntimeError for a bad MUJOCO_GL
        raise NoGLBackend(f"MuJoCo cannot load its OpenGL backend ({type(err).__name__}: {err}); "
                          "unset MUJOCO_GL or set it to egl, or install the backend's libraries "
                          "(Debian: libegl1 libgl1 libegl-mesa0 for EGL, libosmesa6 for OSMesa)") from err


def _os_error_line(err: OSError) -> str:
    """``path: reason`` of an OS error, without Python's ``[Errno N]`` prefix."""
    if err.filename is not None and err.strerror:
        return f"{err.filename}: {err.strerror[0].lower()}{err.strerror[1:]}"
    return str(err)


def _diverged_line(err: Exception, args: argparse.Namespace) -> Optional[str]:
    """The line for MuJoCo's warning that the state blew up (dm_control's ``PhysicsError``), else None."""
    if "dm_control" not in sys.modules:
        return None
    from dm_control.rl.control import PhysicsError

    if not isinstance(err, PhysicsError):
        return None
    source = f" of {args.params}" if getattr(args, "params", None) else ""
    return f"the simulation diverged ({str(err).splitlines()[0]}); check the [twin] values{source}"


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``twin``; returns the exit code."""
    args = parser().parse_args(argv)
    from twin.sim.gl import NoGLBackend

    try:
        if getattr(args, "needs_mujoco", True):
            load_mujoco()
        code = args.handler(args)
    except KeyboardInterrupt:
        print("twin: interrupted (Ctrl-C)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, NoGLBackend) as err:
        print(f"twin: {err}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as err:
        print(f"twin: {_os_error_line(err)}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as err:
        line = _diverged_line(err, args)
        if line is None:
            raise
        print(f"twin: {line}", file=sys.stderr)
        return EXIT_USAGE
    return code or 0
