"""The motor supply: a 9 V battery and an L293D driving four motors by PWM on its enable pins.

Why it works this way, and the numbers measured: ``docs/design-notes.md``, "twin/sim/supply.py".
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class Supply:
    """Battery and driver (Section III; ``twin.sim.chassis_params.ChassisParams`` names their sources)."""

    battery_emf_v: float
    battery_resistance_ohm: float
    bridge_drop_v: float
    pwm_on_enable: bool
    """PWM on the L293D's enable pins (fast decay) rather than on its inputs (slow decay)."""


@dataclass
class DriveState:
    """The circuit after the last step: what a multimeter on the car would read."""

    bus_v: float = 0.0
    """L293D output while enabled (V_b)."""
    battery_a: float = 0.0
    """Mean battery current (I)."""


def terminal_volts(supply: Supply, resistance_ohm: float, duties: Sequence[float],
                   back_emf_v: Sequence[float], state: DriveState) -> list[float]:
    """Equivalent ``dcmotor`` terminal voltage of each motor (its duty, its back-EMF ``e = K w``).

    Solves ``V_b = E - V_drop - R_b I`` with the battery current ``I`` of the motors that
    conduct (``d > 0``; with fast decay also ``V_b > e``: a motor that stops conducting
    raises the others' share, so the set is refined until it holds).
    """
    fast = supply.pwm_on_enable
    open_v = supply.battery_emf_v - supply.bridge_drop_v
    load = supply.battery_resistance_ohm / resistance_ohm
    on = [i for i, d in enumerate(duties) if d > 0.0]
    bus_v = open_v
    for _ in range(len(duties) + 1):  # I = sum d (V_b - e) / R (fast) or sum d (d V_b - e) / R (slow)
        gain = sum(duties[i] * (1.0 if fast else duties[i]) for i in on)
        bus_v = (open_v + load * sum(duties[i] * back_emf_v[i] for i in on)) / (1.0 + load * gain)
        still = [i for i in on if bus_v > back_emf_v[i]] if fast else on
        if still == on:
            break
        on = still
    if fast:
        volts = list(back_emf_v)
        for i in on:
            volts[i] += duties[i] * (bus_v - back_emf_v[i])
    else:
        volts = [d * bus_v for d in duties]
    state.bus_v = bus_v
    state.battery_a = sum((volts[i] - back_emf_v[i]) * (1.0 if fast else duties[i]) for i in on) / resistance_ohm
    return volts
