"""The safety layer that runs any ``Controller``, the same on the twin and on the car.

Each step: the duties clipped to [0, 1]; a NaN or infinite duty, an exception or a reply that
is not a ``Command`` stops both motors for good (``fault``, ``stop_reason``, one line to
``on_fault``, no traceback); the ball out of sight for longer than ``tracker.max_coast_s``
stops the motors until it is seen again, whatever the controller says. The telemetry row
is the controller's own record, or the columns it gives filled in around this layer's
detection of the ball (Eq. 9-15).
"""
from __future__ import annotations

import logging
import math
from dataclasses import fields, replace
from typing import Any, Callable, Collection, Optional

import numpy as np

from controller.follower import Follower
from controller.interface import Command, Controller
from controller.params import Params
from controller.perception import Detection, check_frame, detect
from controller.steering import STOP_COAST_LIMIT, STOP_NOT_FINITE, clip
from controller.telemetry import TelemetryRecord

log = logging.getLogger("controller")

STOP_CONTROLLER_ERROR = "controller_error"
"""Why a step commanded a stop: the controller raised, or its reply was not a ``Command``."""
LAYER_COLUMNS = ("t_s", "frame", "duty_left", "duty_right")
"""The columns only this layer writes: a controller's ``columns`` may not name them."""
_KINDS = {f.name: {"bool": bool, "int": int, "float": float, "str": str}[f.type] for f in fields(TelemetryRecord)}


class ControllerFault(Exception):
    """The controller broke the interface (raised, replied with no duties, gave a bad column)."""


class SafeController:
    """``controller`` behind the safety rules; itself a ``Controller`` whose commands carry a full record.

    Args:
        controller: any object with ``step(frame, t_s)`` (and optionally ``reset()``).
        params: the run's params: the perception of the layer's own detection, ``tracker.max_coast_s``.
        name: how the one line of a fault names the controller.
        reserved: column names the host writes itself (the twin's truth); a controller may not use them.
        keep_mask: the layer's own detection keeps its mask (Eq. 11), for frames.npz.
        on_fault: called once with the line that says why the motors stopped (default: logged as an error;
            the car's ``SafetyGuard.trip``).
    """

    def __init__(self, controller: Controller, params: Params, *, name: str = "",
                 reserved: Collection[str] = (), keep_mask: bool = False,
                 on_fault: Optional[Callable[[str], None]] = None) -> None:
        self.controller = controller
        self.params = params
        self.name = name or type(controller).__name__
        self.reserved = frozenset(reserved)
        self.keep_mask = keep_mask
        self._on_fault = on_fault or (lambda line: log.error("safe stop: %s; motors off", line))
        self._trusted = isinstance(controller, Follower)
        declared = getattr(controller, "extra_columns", None)
        self._declared = None if declared is None else tuple(declared)
        self.reset()

    def reset(self) -> None:
        """Clear the fault and the coast clock, then reset the controller (an exception there is a fault)."""
        self.fault: Optional[str] = None
        self.stop_reason = ""
        self.extra_columns: Optional[tuple[str, ...]] = None
        self._frame = 0
        self._t_seen_s: Optional[float] = None
        reset = getattr(self.controller, "reset", None)
        if reset is not None:
            try:
                reset()
            except Exception as err:  # noqa: BLE001 (any bug of the controller is a safe stop)
                self._trip(STOP_CONTROLLER_ERROR, f"reset raised {error_line(err)}")
        if self._declared is not None:
            self.extra_columns = self._checked_names(self._declared)

    def step(self, frame: np.ndarray, t_s: float) -> Command:
        """One step of the controller on a read-only view of ``frame``; never raises for the controller's faults.

        A frame that is not (H, W, 3) uint8 is the host's fault, not the controller's: ``ValueError``.
        """
        check_frame(frame)
        view = frame.view()
        view.flags.writeable = False
        given: Optional[Command] = None
        if self.fault is None:
            try:
                given = self._checked(self.controller.step(view, t_s), t_s)
            except ControllerFault as err:
                self._trip(STOP_CONTROLLER_ERROR, f"at t_s={t_s:.3f} s: {err}")
            except Exception as err:  # noqa: BLE001 (any bug of the controller is a safe stop)
                self._trip(STOP_CONTROLLER_ERROR, f"step at t_s={t_s:.3f} s raised {error_line(err)}")
        own_record = given is not None and given.record is not None and self._trusted
        detection = given.detection if own_record else detect(frame, self.params, with_mask=self.keep_mask)
        visible = given.record.visible if own_record else detection.visible
        duty_left, duty_right, reason = self._duties(given, t_s, visible)
        record = self._record(given, detection, t_s, duty_left, duty_right, reason)
        self._frame += 1
        return Command(duty_left, duty_right, record, detection, self._extras(given))

    def _checked(self, reply: Any, t_s: float) -> Optional[Command]:
        """The reply as a ``Command`` with float duties, its columns checked; None once NaN or inf tripped."""
        if isinstance(reply, Command):
            command = reply
        elif hasattr(reply, "duty_left") and hasattr(reply, "duty_right"):
            command = Command(reply.duty_left, reply.duty_right,
                              *(getattr(reply, k, None) for k in Command._fields[2:]))
        elif isinstance(reply, (tuple, list, np.ndarray)) and len(reply) == 2:
            command = Command(*reply)
        else:
            raise ControllerFault(f"step returned a {type(reply).__name__}, not a Command(duty_left, duty_right)")
        try:
            duties = float(command.duty_left), float(command.duty_right)
        except (TypeError, ValueError):
            raise ControllerFault(f"duties ({command.duty_left!r}, {command.duty_right!r}) are not numbers") from None
        if not all(math.isfinite(d) for d in duties):
            self._trip(STOP_NOT_FINITE, f"at t_s={t_s:.3f} s: duties ({duties[0]!r}, {duties[1]!r}) are not finite")
            return None
        if command.record is not None and not isinstance(command.record, TelemetryRecord):
            raise ControllerFault(f"record is a {type(command.record).__name__}, not a TelemetryRecord")
        columns = dict(command.columns or {})
        return command._replace(duty_left=duties[0], duty_right=duties[1], columns=self._checked_columns(columns))

    def _checked_columns(self, columns: dict[str, Any]) -> dict[str, Any]:
        """The columns converted to their types; the extra ones fixed by the first step (or ``extra_columns``)."""
        out = {}
        for name, value in columns.items():
            kind = _KINDS.get(name, bool if isinstance(value, (bool, np.bool_)) else float)
            try:
                out[name] = kind(value)
            except (TypeError, ValueError, OverflowError):
                raise ControllerFault(f"column {name!r}: {value!r} is not a {kind.__name__}") from None
        extra = tuple(name for name in out if name not in _KINDS)
        if self.extra_columns is None:
            self.extra_columns = self._checked_names(extra)
        unknown = sorted(set(extra) - set(self.extra_columns))
        if unknown:
            raise ControllerFault(f"column {unknown[0]!r} was not among the first step's {list(self.extra_columns)}")
        owned = sorted(set(out) & set(LAYER_COLUMNS))
        if owned:
            raise ControllerFault(f"column {owned[0]!r} is written by the safety layer, not by a controller")
        return out

    def _checked_names(self, names: tuple[str, ...]) -> tuple[str, ...]:
        for name in names:
            if not isinstance(name, str) or not name or name in self.reserved or name in _KINDS:
                raise ControllerFault(f"extra column {name!r}: must be a new, non-empty name "
                                      "(not a standard or a host column)")
        return names

    def _duties(self, given: Optional[Command], t_s: float, visible: bool) -> tuple[float, float, str]:
        """The duties sent: the controller's clipped to [0, 1]; (0, 0) after a fault or blind too long."""
        if self._t_seen_s is None:
            self._t_seen_s = t_s
        blind_s = t_s - self._t_seen_s
        if visible:
            self._t_seen_s = t_s
        if given is None:
            return 0.0, 0.0, self.stop_reason
        duty_left, duty_right = clip(given.duty_left, 0.0, 1.0), clip(given.duty_right, 0.0, 1.0)
        reason = given.record.stop_reason if given.record is not None else given.columns.get("stop_reason", "")
        if not visible and blind_s > self.params.tracker.max_coast_s and (duty_left or duty_right):
            return 0.0, 0.0, STOP_COAST_LIMIT
        return duty_left, duty_right, reason

    def _record(self, given: Optional[Command], d: Detection, t_s: float, duty_left: float, duty_right: float,
                reason: str) -> TelemetryRecord:
        own = {"t_s": float(t_s), "frame": self._frame, "duty_left": duty_left, "duty_right": duty_right,
               "stop_reason": reason}
        if given is not None and given.record is not None:
            changed = {k: v for k, v in own.items() if getattr(given.record, k) != v}
            return replace(given.record, **changed) if changed else given.record
        nan = math.nan
        standard = {k: v for k, v in ((given.columns or {}) if given is not None else {}).items() if k in _KINDS}
        return TelemetryRecord(**{
            "visible": d.visible, "x_px": d.x_px, "area_px": d.area_px, "range_m": d.range_m,
            "angle_deg": d.angle_deg, "kf_range_m": nan, "kf_angle_deg": nan, "kf_range_rate": nan,
            "kf_angle_rate": nan, "kf_sigma_range_m": nan, "kf_sigma_angle_deg": nan, "kalman_on": False,
            "y_px": d.y_px, "area_pct": d.area_pct, "range_sigma_m": d.range_sigma_m, "peak_score": d.peak_score,
            "coasting": False, "throttle_duty": nan, "command_angle_deg": nan, **standard, **own})

    def _extras(self, given: Optional[Command]) -> dict[str, Any]:
        """The controller's extra columns of this step, in their fixed order (NaN where it gave none)."""
        columns = (given.columns or {}) if given is not None else {}
        return {name: columns.get(name, math.nan) for name in self.extra_columns or ()}

    def _trip(self, reason: str, why: str) -> None:
        """The safe stop: latched until ``reset``; the one line said once."""
        if self.fault is None:
            self.fault = f"controller {self.name}: {why}"
            self.stop_reason = reason
            self._on_fault(self.fault)


def error_line(err: BaseException) -> str:
    """An exception as one line: its type and its message with the line breaks folded."""
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__

