"""What a twin or calibration command runs with, from ``--params`` and ``--preset``: one reading of the file.

The controller's params come from ``controller.params_choice.choose_params`` (``--params FILE`` on top
of its own preset line, else of ``--preset``), the follower's physics from the same file's ``[twin]``
table, and its ``[car]`` table is checked as ``follower-car run`` checks it, so that a file the car
would refuse is refused on the PC too.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

from controller.car.config import choose_checked
from controller.params import BASE_PRESET
from controller.params_choice import ParamsChoice
from twin.sim.chassis_params import ChassisParams, file_chassis


def command_params(params_path: Optional[str | Path], preset_name: Optional[str], default_preset: str = BASE_PRESET,
                   recorded: Optional[Path] = None) -> tuple[ParamsChoice, Optional[ChassisParams]]:
    """The params choice (``choose_params``'s arguments) and the ``[twin]`` physics of its file (None without one)."""
    choice, _ = choose_checked(params_path, preset_name, default_preset, recorded)
    return choice, file_chassis(choice.file)
