"""The interface every controller meets, on the twin and on the car: camera frame in, two duties out.

A controller is any object with ``step(frame, t_s) -> Command`` (and, when it keeps state,
``reset()``). ``controller.follower.Follower`` is one; ``controller.safety_layer.SafeController``
runs any of them behind the same safety rules, and ``controller.loader`` builds one by name.

>>> class Straight:
...     def reset(self) -> None: ...
...     def step(self, frame, t_s):
...         return Command(0.5, 0.5, columns={"my_gain": 1.0})
>>> isinstance(Straight(), Controller)
True
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, NamedTuple, Optional, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from controller.perception import Detection
    from controller.telemetry import TelemetryRecord


class Command(NamedTuple):
    """What one step commands, and why.

    ``duty_left``, ``duty_right``: PWM duties of the wheel pairs, in [0, 1]. ``record``: the
    step's whole telemetry row, when the controller keeps one (the ``Follower``). ``detection``:
    the ball as the controller saw it (Eq. 9-15), when it looked. ``columns``: telemetry values
    by column name; names of ``controller.telemetry.COLUMNS`` fill those columns, any other
    name is one of the controller's extra columns, written after the standard ones.
    """

    duty_left: float
    duty_right: float
    record: Optional["TelemetryRecord"] = None
    detection: Optional["Detection"] = None
    columns: Optional[Mapping[str, Any]] = None


@runtime_checkable
class Controller(Protocol):
    """Frames with capture times in, duties out; the same object runs in the twin and on the car."""

    def reset(self) -> None:
        """Forget every frame seen so far: the start of a run (or of a drive on the car)."""

    def step(self, frame: np.ndarray, t_s: float) -> Command:
        """One control step on an (H, W, 3) RGB uint8 frame (read-only) captured at ``t_s`` seconds."""
