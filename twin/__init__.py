"""The MuJoCo digital twin of the follower car and the leader truck.

    import twin
    result = twin.run(twin.RunConfig(twin.get_scenario("circle")))
    frame = twin.render_onboard(twin.Pose2D(0, 0, 0), twin.Pose2D(0.8, 0, 0))  # (60, 80, 3) uint8

Importing ``twin`` does nothing: the names below load on first use (PEP 562), and the first one
that needs MuJoCo chooses its OpenGL backend first (``twin.sim.gl.choose_backend``).
"""
from __future__ import annotations

import importlib
from typing import Any

_HOMES = {"run": "twin.run", "RunConfig": "twin.run", "RunResult": "twin.run",
          "get_scenario": "twin.scenario.catalog", "SCENARIOS": "twin.scenario.catalog",
          "Scenario": "twin.scenario.scenario_types", "Pose2D": "twin.sim.pose",
          "CameraConfig": "twin.sim.camera_config", "WorldOptions": "twin.sim.world",
          "render_onboard": "twin.sim.onboard_camera", "render_overhead": "twin.viz.render"}
_LIGHT = ("twin.scenario.catalog", "twin.scenario.scenario_types", "twin.sim.pose", "twin.sim.camera_config")
"""Homes that load no MuJoCo."""

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'twin' has no attribute {name!r}")
    if _HOMES[name] not in _LIGHT:
        from twin.sim.gl import choose_backend

        choose_backend()
    return getattr(importlib.import_module(_HOMES[name]), name)
