"""A run's configuration as flat, named axes: what a sweep varies and ``twin run --set`` sets.

A cell of a sweep is a dict of axes, every value a TOML scalar::

    {"scenario": "left-turn", "kalman": False, "seed": 3, "params.steering.desired_range_m": 0.45,
     "camera.rate_hz": 15.0, "scene.light_level": 0.8, "fault.drop_probability": 0.1}

``run_config`` turns it into the ``twin.run.RunConfig`` that ``twin run`` makes from the same
choices, so a cell's run is the run of ``twin run SCENARIO --preset P [--no-kalman] --seed S
--set AXIS=VALUE ...``. The axes:

- ``scenario``, ``preset``, ``kalman``, ``seed``, ``duration_s``, ``controller`` (``module:factory`` or
  ``path/to/file.py:factory``, ``controller.loader``; a relative path from the working directory), ``physics``
  (``default`` or ``fast``, ``twin.sim.world.PHYSICS``);
- ``params.SECTION.FIELD``: the controller's params (``controller.params``);
- ``camera.FIELD``, ``exposure.FIELD``: the camera (``twin.sim.onboard_camera``);
- ``twin.FIELD``: the follower's physics, a params file's ``[twin]`` table (``twin.sim.chassis_params``);
- ``scene.FIELD``: the room's look (``twin.scenario.room_look``); ``fault.FIELD``: faults (``twin.scenario.faults``);
- ``leader.FIELD``: the truck's drive and marker (``twin.sim.leader_config``: ``leader.drive = "proportional"``).
"""
from __future__ import annotations

import dataclasses
import tomllib
from typing import Any, Mapping

from controller.fields import replace_from_table
from controller.loader import resolve
from controller.params import Params, params_from_dict, preset
from twin.run import RunConfig
from twin.scenario.catalog import get_scenario
from twin.scenario.faults import FaultConfig
from twin.scenario.room_look import LookConfig
from twin.sim.camera_config import CameraConfig, ExposureConfig
from twin.sim.chassis_params import ChassisParams, model_chassis
from twin.sim.leader_config import LeaderConfig

RUN_AXES = ("scenario", "preset", "kalman", "seed", "duration_s", "controller", "physics")
"""Axes of one name; ``scenario`` is required."""
AXIS_DEFAULTS = {"preset": "paper", "kalman": True}
"""What a cell runs unless it says otherwise (``twin run``'s defaults)."""
_DEFAULTS = {**AXIS_DEFAULTS, "seed": 0, "duration_s": None, "controller": None, "physics": "default"}
_GROUPS = {  # prefix -> the dataclass whose fields it names
    "camera": CameraConfig, "exposure": ExposureConfig, "twin": ChassisParams,
    "scene": LookConfig, "fault": FaultConfig, "leader": LeaderConfig,
}


def _field_names(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if f.name != "exposure"]


def check_axis(name: str) -> None:
    """``ValueError`` naming ``name`` when it is no axis."""
    if name in RUN_AXES:
        return
    prefix, _, rest = name.partition(".")
    if prefix == "params":
        section, _, field = rest.partition(".")
        sections = [f.name for f in dataclasses.fields(Params)]
        if section not in sections:
            raise ValueError(f"{name}: unknown axis; params has the sections {sections}")
        known = [f.name for f in dataclasses.fields(getattr(preset("paper"), section))]
        if field not in known:
            raise ValueError(f"{name}: unknown axis; params.{section} has {known}")
        return
    if prefix not in _GROUPS:
        raise ValueError(f"{name}: unknown axis; expected one of {list(RUN_AXES)} or "
                         f"params.SECTION.FIELD, {', '.join(p + '.FIELD' for p in _GROUPS)}")
    known = _field_names(_GROUPS[prefix])
    if rest not in known:
        raise ValueError(f"{name}: unknown axis; {prefix} has {known}")


def _grouped(axes: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    groups: dict[str, dict[str, Any]] = {}
    for name, value in axes.items():
        check_axis(name)
        if name in RUN_AXES:
            continue
        prefix, _, rest = name.partition(".")
        if prefix == "params":
            section, _, field = rest.partition(".")
            groups.setdefault("params", {}).setdefault(section, {})[field] = value
        else:
            groups.setdefault(prefix, {})[rest] = value
    return groups


def apply_axes(config: RunConfig, axes: Mapping[str, Any]) -> RunConfig:
    """``config`` with the grouped axes (every axis but ``RUN_AXES``) replaced; errors name the axis."""
    groups = _grouped(axes)
    params = params_from_dict(groups["params"], base=config.params) if "params" in groups else config.params
    exposure = replace_from_table(config.camera.exposure, "exposure", groups.get("exposure", {}))
    camera = replace_from_table(config.camera, "camera", {**groups.get("camera", {}), "exposure": exposure})
    chassis = config.chassis
    if "twin" in groups:
        chassis = replace_from_table(chassis or model_chassis(), "twin", groups["twin"])
    look = replace_from_table(config.look, "scene", groups.get("scene", {}))
    faults = replace_from_table(config.faults, "fault", groups.get("fault", {}))
    leader = replace_from_table(config.leader, "leader", groups.get("leader", {}))
    return dataclasses.replace(config, params=params, camera=camera, chassis=chassis, look=look, faults=faults,
                               leader=leader)


def run_config(cell: Mapping[str, Any]) -> RunConfig:
    """The run of a cell: the scenario and preset, the filter on or off, the seed, then the other axes."""
    if "scenario" not in cell:
        raise ValueError("scenario: every cell needs one")
    values = {**_DEFAULTS, **{k: v for k, v in cell.items() if k in RUN_AXES}}
    params = preset(values["preset"])
    if not isinstance(values["kalman"], bool):
        raise ValueError(f"kalman: expected true or false, got {values['kalman']!r}")
    params = params.with_kalman(values["kalman"])
    if isinstance(values["seed"], bool) or not isinstance(values["seed"], int) or values["seed"] < 0:
        raise ValueError(f"seed: expected a whole number >= 0, got {values['seed']!r}")
    controller = None if values["controller"] is None else resolve(values["controller"]).spec
    config = RunConfig(get_scenario(values["scenario"]), params, seed=values["seed"],
                       duration_s=None if values["duration_s"] is None else float(values["duration_s"]),
                       preset_name=values["preset"], controller=controller, physics=values["physics"])
    config = apply_axes(config, {k: v for k, v in cell.items() if k not in RUN_AXES})
    config.run_duration_s  # noqa: B018  (checks the duration and the faults' times)
    return config


def axis_value(config: RunConfig, name: str) -> Any:
    """The value ``config`` has on the axis ``name`` (not of ``RUN_AXES``)."""
    check_axis(name)
    prefix, _, rest = name.partition(".")
    if prefix == "params":
        section, _, field = rest.partition(".")
        return getattr(getattr(config.params, section), field)
    owner = {"camera": config.camera, "exposure": config.camera.exposure, "twin": config.chassis or model_chassis(),
             "scene": config.look, "fault": config.faults, "leader": config.leader}[prefix]
    return getattr(owner, rest)


def parse_setting(text: str) -> tuple[str, Any]:
    """``AXIS=VALUE`` of ``twin run --set``: the value as TOML (``0.3``, ``true``, ``"left"``) or a bare word."""
    name, sep, raw = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ValueError(f"--set {text!r}: expected AXIS=VALUE, e.g. fault.drop_probability=0.1")
    check_axis(name)
    if name in RUN_AXES:
        raise ValueError(f"--set {name}: use twin run's own option for it")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return name, value
