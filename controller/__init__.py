"""The follower car's brain: perception (Eq. 9-15), Kalman tracker (Eq. 16-20) and steering (Eq. 21).

It imports numpy and filterpy only (OpenCV optionally), never MuJoCo, so the same
package runs on the Raspberry Pi Zero W and in the twin. The names below load on first use
(PEP 562), so that ``import controller.tomlfile`` (``twin list`` reads scenario files) loads
neither filterpy nor SciPy.
"""
from __future__ import annotations

import importlib
from typing import Any

_HOMES = {"Command": "controller.interface", "Controller": "controller.interface", "Follower": "controller.follower",
          "SafeController": "controller.safety_layer", "Params": "controller.params",
          "load_params": "controller.params", "preset": "controller.params", "save_params": "controller.params",
          "Detection": "controller.perception", "detect": "controller.perception"}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'controller' has no attribute {name!r}")
    return getattr(importlib.import_module(_HOMES[name]), name)
