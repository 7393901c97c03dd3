"""Teach dm_control's MJCF parser MuJoCo 4's ``<dcmotor>`` actuator.

dm_control 1.0.52 ships a schema that predates ``<dcmotor>`` (it knows the ``dcmotor``
dyn/gain/bias types of ``<general>``, not the shortcut element with ``nominal`` and
``lugre``). The follower's motors are written with the readable shortcut, so before
parsing we add a ``dcmotor`` element, built from ``general`` plus the attributes of the
MuJoCo 4.0 XML reference (actuator/dcmotor), to the actuator and default sections.
Remove this module once dm_control's schema lists ``dcmotor``.
"""
from __future__ import annotations

import collections
import copy

from dm_control.mjcf import attribute, schema

_DCMOTOR_ARRAYS = {  # attribute -> length, from the XML reference of actuator/dcmotor
    "motorconst": 2,
    "nominal": 3,
    "saturation": 3,
    "inductance": 2,
    "cogging": 3,
    "controller": 6,
    "thermal": 6,
    "lugre": 5,
}
_GENERAL_ONLY = ("dyntype", "gaintype", "biastype", "dynprm", "gainprm", "biasprm", "actdim")


def _dcmotor_spec(general: schema.ElementSpec) -> schema.ElementSpec:
    attributes = collections.OrderedDict(
        (name, copy.deepcopy(spec))
        for name, spec in general.attributes.items()
        if name not in _GENERAL_ONLY
    )
    attributes["resistance"] = schema.AttributeSpec(
        "resistance", attribute.Float, False, False, "replace", {})
    attributes["input"] = schema.AttributeSpec(
        "input", attribute.String, False, False, "replace", {})
    for name, length in _DCMOTOR_ARRAYS.items():
        attributes[name] = schema.AttributeSpec(
            name, attribute.Array, False, False, "replace", {"length": length, "dtype": float})
    return general._replace(name="dcmotor", attributes=attributes)


def ensure_dcmotor() -> None:
    """Add ``dcmotor`` to the actuator and default sections of dm_control's schema (idempotent)."""
    default = schema.MUJOCO.children["default"]
    for section in (schema.MUJOCO.children["actuator"], default, default.children["default"]):
        if "dcmotor" not in section.children:
            section.children["dcmotor"] = _dcmotor_spec(section.children["general"])
