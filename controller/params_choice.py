"""Which params a command runs with: ``--params``, ``--preset`` and a run folder's own ``params.toml``.

``--params FILE`` means the same on every command (``twin run``, ``twin calibrate``,
``twin replay-duties``, ``twin reenact``, ``follower-car run``, ``follower-replay`` ...):
FILE's tables on top of its own ``preset =`` line when it has one, else on top of ``--preset``,
else of the command's default preset. Without ``--params``: ``--preset``; else, for a command that
reads a run folder, the folder's own ``params.toml``; else the default preset.

>>> choose_params(None, "flown2019").source
'preset flown2019 (--preset)'
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from controller.params import BASE_PRESET, Params, ParamsFile, preset, read_params_file


@dataclass(frozen=True)
class ParamsChoice:
    """The params a command runs with, the file they were read from, and where they come from."""

    params: Params
    preset_name: str
    """The preset the params start from (the file's line, ``--preset`` or the default)."""
    file: Optional[ParamsFile]
    """The params file read (``--params`` or the run's own), whose other tables its owners take; None: a preset."""
    source: str
    """Where the params come from, in words, for the command's report."""


def choose_params(params_path: Optional[str | Path], preset_name: Optional[str], default_preset: str = BASE_PRESET,
                  recorded: Optional[Path] = None) -> ParamsChoice:
    """The params of ``--params params_path`` and ``--preset preset_name`` (either may be None).

    ``recorded``: the run folder's own ``params.toml``, used when neither is given and it exists
    (on top of its own preset line, else of ``default_preset``). Errors name the file.
    """
    if params_path is not None:
        file = read_params_file(params_path)
        base, whose = ((file.preset_name, "its preset line") if file.preset_name else
                       (preset_name, "--preset") if preset_name else (default_preset, "the default"))
        return ParamsChoice(file.params(preset(base)), base, file,
                            f"{params_path} (--params) on preset {base} ({whose})")
    if preset_name:
        return ParamsChoice(preset(preset_name), preset_name, None, f"preset {preset_name} (--preset)")
    if recorded is not None and recorded.exists():
        file = read_params_file(recorded)
        base = file.preset_name or default_preset
        return ParamsChoice(file.params(preset(base)), base, file, f"{recorded} (recorded with the run)")
    assumed = (f" (assumed: the folder has no {recorded.name}; give --preset or --params)" if recorded is not None
               else " (the default)")
    return ParamsChoice(preset(default_preset), default_preset, None, f"preset {default_preset}{assumed}")
