"""``twin run --view``: the closed loop streamed to the web viewer as it runs, paced at a speed.

``LiveView`` is the loop's observer (``twin.run.FrameObserver``): before the first frame it
starts the web viewer on the loop's own model and waits for a browser; on every frame it keeps
the traces, sleeps until the frame's time at ``speed`` times real time (None: no pacing) and
streams the scene and the panel. The browser only watches: the run is the same with or without it.
"""
from __future__ import annotations

import time
from typing import Optional

import numpy as np

from controller.interface import Command
from twin.sim.physics import TwinPhysics
from twin.viz.viewer_panels import TRACE_COLUMNS, PanelSnapshot, TraceBuffer
from twin.viz.web_viewer import ViewOptions, WebView, check_port_free

MAX_SPEED = 1000.0
"""Fastest pacing a number may ask for; ``max`` runs unpaced."""


def parse_speed(text: str) -> Optional[float]:
    """``--speed``: a factor of real time in (0, ``MAX_SPEED``], or ``max`` (None: as fast as it runs)."""
    if text.strip().lower() == "max":
        return None
    try:
        speed = float(text)
    except ValueError:
        speed = float("nan")
    if not 0 < speed <= MAX_SPEED:
        raise ValueError(f"--speed: must be a factor of real time in (0, {MAX_SPEED:g}] or 'max', got {text!r}")
    return speed


class LiveView:
    """The closed loop's observer that shows each frame in the browser; a context manager that stops the viewer."""

    def __init__(self, options: ViewOptions = ViewOptions(), *, speed: Optional[float] = 1.0, rate_hz: float = 15.0,
                 title: str = "twin run") -> None:
        check_port_free(options.host, options.port)  # before the world is built
        self.options, self.speed, self.title = options, speed, title
        self.view: Optional[WebView] = None
        self._traces = TraceBuffer(rate_hz)
        self._start_wall_s = self._start_t_s = 0.0
        self._last: Optional[tuple[float, np.ndarray, Optional[np.ndarray]]] = None

    def start(self, physics: TwinPhysics) -> None:
        """Start the viewer on the run's model, show the start and wait for a browser (``ValueError`` after
        the options' timeout); the pacing counts from here."""
        self.view = WebView(physics.model.ptr, self.options, title=self.title)
        print(self.view.announce(), flush=True)
        self.view.show(physics.data.ptr, force=True)
        self.view.wait_for_browser()
        self._start_wall_s, self._start_t_s = time.monotonic(), float(physics.data.time)

    def __call__(self, physics: TwinPhysics, command: Command, truth: dict, image: np.ndarray) -> None:
        record = command.record
        self._traces.add({"t_s": record.t_s, **{c: getattr(record, c) for c in TRACE_COLUMNS if hasattr(record, c)},
                          **truth})
        self._last = (record.t_s, image, command.detection.mask if command.detection is not None else None)
        if self.speed is not None:
            ahead_s = self._start_wall_s + (record.t_s - self._start_t_s) / self.speed - time.monotonic()
            if ahead_s > 0:
                time.sleep(ahead_s)
        if self.view.running:
            self.view.show(physics.data.ptr, self._panel)

    def _panel(self) -> PanelSnapshot:
        t_s, image, mask = self._last
        return PanelSnapshot(t_s, np.array(image), None if mask is None else np.array(mask), self._traces.arrays())

    def close(self) -> None:
        if self.view is not None:
            self.view.close()

    def __enter__(self) -> "LiveView":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
