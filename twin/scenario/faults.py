"""Faults of the car's hardware, injected into a closed-loop run: lost frames, stalls, late commands,
a weak motor, a draining battery.

``FaultConfig`` is data (a scenario's, a sweep spec's ``fault.*`` axes, ``twin run --set
fault.KEY=VALUE``); ``FaultInjector`` applies it frame by frame in ``twin.run.ClosedLoop``:

- **dropped frames**: each frame is lost with ``drop_probability``; a burst of ``burst_frames``
  lost frames starts with ``burst_probability`` (the Pi's capture thread falling behind);
- **camera stall**: no frame from ``stall_start_s`` for ``stall_duration_s``;
- **latency spikes**: a frame's command reaches the motors ``latency_spike_s`` later than the
  camera's ``latency_s``, with ``latency_spike_probability``; commands keep their order;
- **weak or dead motor**: from ``motor_fault_s`` on, the ``motor_side`` motors get
  ``motor_factor`` of their duty (0: dead, the enable never goes high, the motors coast);
- **draining battery**: the battery's EMF falls by ``battery_drain_v_per_min``.

The controller never learns of a fault; it only sees longer frame intervals, late or weak
motion. Each run with a fault has the ``FAULT_COLUMNS`` in its telemetry (``range_angle.png``
marks them with ``draw_faults``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np

from twin.sim.pose import MAX_LATENCY_S

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from twin.sim.physics import TwinPhysics

SIDES = ("left", "right")
FAULT_COLUMNS = ("fault_dropped_frames", "fault_latency_s", "fault_duty_factor_left",
                 "fault_duty_factor_right", "fault_battery_emf_v")
"""Telemetry columns of a run with faults: frames lost before this one, this frame's command
latency, the share of the duty each side's motors get, the battery's EMF now."""


@dataclass(frozen=True)
class FaultConfig:
    """What goes wrong in a run; the defaults are a healthy car."""

    drop_probability: float = 0.0
    burst_probability: float = 0.0
    burst_frames: int = 3
    stall_start_s: float = 0.0
    stall_duration_s: float = 0.0
    latency_spike_probability: float = 0.0
    latency_spike_s: float = 0.3
    motor_side: str = "left"
    motor_factor: float = 1.0
    motor_fault_s: float = 0.0
    battery_drain_v_per_min: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "motor_side":
                if value not in SIDES:
                    raise ValueError(f"fault.motor_side: must be one of {list(SIDES)}, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"fault.{f.name}: expected a finite number >= 0, got {value!r}")
        for name in ("drop_probability", "burst_probability", "latency_spike_probability", "motor_factor"):
            if getattr(self, name) > 1.0:
                raise ValueError(f"fault.{name}: must be in [0, 1], got {getattr(self, name)!r}")
        if self.drop_probability == 1.0:
            raise ValueError("fault.drop_probability: must be < 1 (every frame lost is no run)")
        if not isinstance(self.burst_frames, int) or self.burst_frames < 1:
            raise ValueError(f"fault.burst_frames: expected a whole number >= 1, got {self.burst_frames!r}")
        if self.latency_spike_s > MAX_LATENCY_S:
            raise ValueError(f"fault.latency_spike_s: must be <= {MAX_LATENCY_S:g} s, got {self.latency_spike_s!r}")

    @property
    def active(self) -> bool:
        """Anything differs from a healthy car."""
        return self != FaultConfig()

    def check_times(self, duration_s: float) -> None:
        """``ValueError`` naming the key when a fault starts at or after the run's end."""
        for name, used in (("stall_start_s", self.stall_duration_s > 0), ("motor_fault_s", self.motor_factor < 1)):
            if used and getattr(self, name) >= duration_s:
                raise ValueError(f"fault.{name}: {getattr(self, name)!r} s is past the run's {duration_s:g} s")


class FaultInjector:
    """Applies a ``FaultConfig`` to one run; its draws come from the run's seed only."""

    def __init__(self, config: FaultConfig, rng: np.random.Generator, latency_s: float, battery_emf_v: float) -> None:
        self.config = config
        self.rng = rng
        self.latency_s = latency_s
        self.battery_emf_v0 = battery_emf_v
        self._burst_left = 0
        self._row = {c: 0.0 for c in FAULT_COLUMNS}

    def _lost(self, t_s: float) -> bool:
        c = self.config
        drop, burst = self.rng.random(2)  # two draws per frame, whatever the outcome
        if c.stall_start_s <= t_s < c.stall_start_s + c.stall_duration_s:
            return True
        if self._burst_left > 0:
            self._burst_left -= 1
            return True
        if burst < c.burst_probability:
            self._burst_left = c.burst_frames - 1
            return True
        return drop < c.drop_probability

    def next_capture_s(self, next_s: Callable[[], float], duration_s: float) -> float:
        """The capture time of the next delivered frame (``next_s``: the camera's clock); counts the lost ones."""
        dropped, t_s = 0, next_s()
        while t_s <= duration_s and self._lost(t_s):
            dropped, t_s = dropped + 1, next_s()
        self._row["fault_dropped_frames"] = dropped
        return t_s

    def battery_at(self, t_s: float) -> float:
        """The battery's EMF at ``t_s``."""
        return self.battery_emf_v0 - self.config.battery_drain_v_per_min * t_s / 60.0

    def command(self, physics: TwinPhysics, t_s: float, duty_left: float, duty_right: float) -> tuple[float, float]:
        """Set the battery and this command's latency on ``physics``; the duties the motors will get."""
        c = self.config
        spike = self.rng.random() < c.latency_spike_probability
        latency_s = min(self.latency_s + (c.latency_spike_s if spike else 0.0), MAX_LATENCY_S)
        physics.set_command_latency(latency_s)
        battery_v = self.battery_at(t_s)
        physics.set_battery_emf_v(battery_v)
        factor = c.motor_factor if t_s >= c.motor_fault_s else 1.0
        factors = {side: factor if side == c.motor_side else 1.0 for side in SIDES}
        self._row.update(fault_latency_s=latency_s, fault_duty_factor_left=factors["left"],
                         fault_duty_factor_right=factors["right"], fault_battery_emf_v=battery_v)
        return duty_left * factors["left"], duty_right * factors["right"]

    def row(self) -> dict[str, float]:
        """This frame's ``FAULT_COLUMNS``."""
        return dict(self._row)


FAULT_COLOR = "tab:purple"


def draw_faults(ax: Axes, cols: Mapping[str, np.ndarray]) -> None:
    """Mark a run's faults on a time axis: lost frames as ticks at the top, late commands as dots,
    a weakened motor or a battery below 95 % of its start as a purple band along the bottom."""
    if "fault_dropped_frames" not in cols:
        return
    t = cols["t_s"]
    lost = cols["fault_dropped_frames"] > 0
    if lost.any():
        ax.plot(t[lost], np.full(lost.sum(), 0.97), "|", ms=8, color=FAULT_COLOR,
                transform=ax.get_xaxis_transform(), label="frames lost before")
    late = cols["fault_latency_s"] > cols["fault_latency_s"].min()
    if late.any():
        ax.plot(t[late], np.full(late.sum(), 0.92), ".", ms=4, color="tab:orange",
                transform=ax.get_xaxis_transform(), label="late command")
    weak = (np.minimum(cols["fault_duty_factor_left"], cols["fault_duty_factor_right"]) < 1.0) | (
        cols["fault_battery_emf_v"] < 0.95 * cols["fault_battery_emf_v"][0])
    if weak.any():
        ax.fill_between(t, 0.0, 0.03, where=weak, color=FAULT_COLOR, alpha=0.6, lw=0,
                        transform=ax.get_xaxis_transform(), label="weak motor / battery")
