"""The onboard camera's frame size: 80x60 pixels (report Section V), what the controller is tuned for.

The car's camera (``CarParams.camera_width_px``), the twin's (``twin.sim.onboard_camera.CameraConfig``, and the
``resolution`` of ``models/follower/follower.xml``'s ``onboard`` camera, checked by a test) and a run
folder without frames all take it from here.
"""
from __future__ import annotations

FRAME_WIDTH_PX = 80
FRAME_HEIGHT_PX = 60
FRAME_SHAPE = (FRAME_HEIGHT_PX, FRAME_WIDTH_PX)
"""(rows, columns), numpy's order."""
