"""The web viewer's panel: the onboard frame and its mask, the range, angle and duty traces, playback.

A Studio viewer plugin (``mujoco.studio`` Dear ImGui and ImPlot seams): the sim side sends a
``PanelSnapshot`` (latest wins), the plugin uploads the frame and the mask as textures and
draws one window beside the scene. For a recorded run the window also has play/pause and a
time slider, which send ``PlaybackControl`` events back to the sim side.
"""
from __future__ import annotations

import dataclasses
from collections import deque
from typing import Mapping, Optional

import mujoco
import numpy as np
from mujoco.studio import messages, plugin
from mujoco.studio.dear_imgui import dear_imgui as imgui
from mujoco.studio.implot import implot

TRACES = (
    ("range (m)", (0.0, 3.0), (("range_m", "measured"), ("kf_range_m", "filtered"), ("true_range_m", "true"))),
    ("angle (deg)", (-40.0, 40.0), (("angle_deg", "measured"), ("kf_angle_deg", "filtered"),
                                    ("true_angle_deg", "true"))),
    ("duty", (0.0, 1.0), (("duty_left", "left"), ("duty_right", "right"))),
)
"""The plots: a title, the initial y range, and the telemetry columns drawn (those a run has) with their labels."""
TRACE_COLUMNS = tuple(column for _, _, lines in TRACES for column, _ in lines)
WINDOW_S = 20.0
"""The traces show the last 20 s."""
IMAGE_SCALE = 2
"""The 80x60 frame is drawn 160x120."""
PANEL_WIDTH_PX = 2 * 80 * IMAGE_SCALE + 24
PLOT_HEIGHT_PX = 120
FOLLOWED = ("follower/chassis", "truck/ball_center")
"""The body and the site the camera keeps in view: the follower and the truck's ball."""


@dataclasses.dataclass(frozen=True)
class Playback:
    """Where a recorded run's playback is."""

    duration_s: float
    playing: bool


@dataclasses.dataclass(frozen=True)
class PanelSnapshot(messages.Snapshot):
    """What the panel shows at ``t_s``: the frame, its mask and the traces up to then."""

    t_s: float
    frame: Optional[np.ndarray] = None
    """(H, W, 3) uint8."""
    mask: Optional[np.ndarray] = None
    """(H, W) bool."""
    traces: Mapping[str, np.ndarray] = dataclasses.field(default_factory=dict)
    """``t_s`` and some of ``TRACE_COLUMNS``, equal lengths."""
    playback: Optional[Playback] = None


@dataclasses.dataclass(frozen=True)
class PlaybackControl(messages.Event):
    """A request of the page: play (True) or pause (False), and/or go to ``seek_s``."""

    playing: Optional[bool] = None
    seek_s: Optional[float] = None


class TraceBuffer:
    """The last ``WINDOW_S`` of the traces, as rows arrive one frame at a time."""

    def __init__(self, rate_hz: float, columns: tuple[str, ...] = TRACE_COLUMNS) -> None:
        size = max(int(WINDOW_S * rate_hz * 1.5), 16)
        self._rows = {name: deque(maxlen=size) for name in ("t_s", *columns)}

    def add(self, values: Mapping[str, float]) -> None:
        for name, row in self._rows.items():
            row.append(float(values.get(name, np.nan)))

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: np.fromiter(row, float, len(row)) for name, row in self._rows.items()}


def _rgba(image: np.ndarray) -> bytes:
    rgb = np.asarray(image, np.uint8)
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[..., None], 3, axis=2)
    alpha = np.full(rgb.shape[:2] + (1,), 255, np.uint8)
    return np.ascontiguousarray(np.concatenate([rgb, alpha], axis=2)).tobytes()


class TwinPanels(plugin.ViewerPlugin):
    """Viewer side: draws the latest ``PanelSnapshot`` in a window on the right of the scene."""

    NAME = "Follower###twin-panel"

    def __init__(self) -> None:
        self._panel: Optional[PanelSnapshot] = None
        self._fresh = False
        self._textures = {"frame": 0, "mask": 0}
        self.follow = True
        """Keep both cars in view (the page's checkbox); off, the camera is the user's."""

    @messages.handler
    def _on_panel(self, panel: PanelSnapshot) -> None:
        self._panel, self._fresh = panel, True

    @messages.handler
    def _on_update(self, _: messages.UpdateEvent) -> None:
        if self.follow:
            self._aim_camera()
        panel = self._panel
        if panel is None or not self._fresh:
            return
        self._fresh = False
        mask = None if panel.mask is None else panel.mask * np.uint8(255)
        for key, image in (("frame", panel.frame), ("mask", mask)):
            if image is not None:
                h, w = image.shape[:2]
                self._textures[key] = self.viewer.upload_image(self._textures[key], _rgba(image), w, h, 4)

    def _aim_camera(self) -> None:
        """Look down at the midpoint of the two cars, from far enough to see both."""
        model, data, camera = self.viewer.model, self.viewer.data, self.viewer.camera
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, FOLLOWED[0])
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, FOLLOWED[1])
        if body < 0 or site < 0:
            return
        follower, ball = data.xpos[body], data.site_xpos[site]
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = (follower + ball) / 2
        camera.distance = max(1.6, 1.8 * float(np.linalg.norm(ball[:2] - follower[:2])) + 0.8)

    @messages.handler
    def _on_model(self, _: messages.PostModelEvent) -> None:
        """The view's angle, set once: from behind the start, 50 deg down."""
        self.viewer.camera.elevation, self.viewer.camera.azimuth = -50.0, 200.0

    @messages.handler
    def _on_build(self, _: messages.BuildGuiEvent) -> None:
        if self._panel is not None:
            self.submit_hosted_gui(self.NAME, self._build, description="onboard camera, mask and traces")

    @messages.handler
    def _on_host(self, event: messages.HostGuiEvent) -> None:
        """Place the window on the right, once; the user may move it."""
        for gui in event.guis:
            if gui.id == self.NAME.split("###")[-1] and gui.open and event.claim(gui):
                size = imgui.GetIO().DisplaySize
                imgui.SetNextWindowPos(imgui.Vec2(max(size.x - PANEL_WIDTH_PX - 10, 0), 10), imgui.Cond.FirstUseEver)
                imgui.SetNextWindowSize(imgui.Vec2(PANEL_WIDTH_PX, min(size.y - 60, 640)), imgui.Cond.FirstUseEver)
                expanded, gui.open = imgui.Begin(gui.name, gui.open)
                if expanded:
                    event.build(gui)
                imgui.End()

    def _build(self) -> None:
        panel = self._panel
        imgui.Text(f"t = {panel.t_s:6.2f} s")
        imgui.SameLine()
        _, self.follow = imgui.Checkbox("keep both cars in view", self.follow)
        if panel.playback is not None:
            self._playback_controls(panel)
        for key, image in (("frame", panel.frame), ("mask", panel.mask)):
            if image is not None and self._textures[key]:
                h, w = image.shape[:2]
                imgui.Image(self._textures[key], imgui.Vec2(w * IMAGE_SCALE, h * IMAGE_SCALE))
                imgui.SameLine()
        imgui.NewLine()
        traces = panel.traces
        if "t_s" not in traces or not len(traces["t_s"]):
            return
        t = traces["t_s"]
        for title, (low, high), lines in TRACES:
            shown = [(c, label) for c, label in lines if c in traces and np.isfinite(traces[c]).any()]
            if shown and implot.BeginPlot(title, imgui.Vec2(-1, PLOT_HEIGHT_PX)):
                implot.SetupAxisLimits(implot.Axis.X1, panel.t_s - WINDOW_S, panel.t_s, implot.Cond.Always)
                implot.SetupAxisLimits(implot.Axis.Y1, low, high, implot.Cond.Once)
                implot.SetupLegend(implot.Location.NorthWest, implot.LegendFlags.Horizontal)
                for column, label in shown:
                    implot.PlotLine(label, t, traces[column])
                implot.EndPlot()

    def _playback_controls(self, panel: PanelSnapshot) -> None:
        playback = panel.playback
        if imgui.Button("Pause" if playback.playing else "Play"):
            self.viewer.send_to_sim(PlaybackControl(playing=not playback.playing))
        imgui.SameLine()
        changed, t_s = imgui.SliderFloat("###time", panel.t_s, 0.0, playback.duration_s, "%.2f s")
        if changed:
            self.viewer.send_to_sim(PlaybackControl(seek_s=float(t_s)))
