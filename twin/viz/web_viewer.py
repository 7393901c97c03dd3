"""The twin in a browser: MuJoCo Studio's web viewer (``mujoco.studio``) on one local port.

``WebView`` starts Studio's web viewer in a thread: it serves the page, the compiled model and
the twin's state on one port, and the browser renders the scene with WebAssembly and WebGL.
The viewer has no authentication, so it binds 127.0.0.1 unless a host is named; it never
opens a browser. ``show`` copies the physics' state into the viewer's own ``MjData`` (the
browser can never change the run) and streams it, with the panel of ``twin.viz.viewer_panels``,
at most ``MAX_STREAM_HZ`` times a second of wall time.
"""
from __future__ import annotations

import logging
import math
import socket
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import mujoco
import numpy as np
from mujoco.studio import launch_web, messages, plugin, viewer_protocol
from mujoco.studio.web import web_server

from twin.viz.viewer_panels import PanelSnapshot, PlaybackControl, TwinPanels

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
MAX_STREAM_HZ = 60.0
"""The browser draws at 60 Hz: states sent faster are dropped by Studio anyway."""
START_TIMEOUT_S = 30.0
"""How long Studio's viewer thread may take to bind its port and start."""
_STATE_SIG = int(mujoco.mjtState.mjSTATE_INTEGRATION)
"""What is streamed: time, joints, controls and the mocap bodies (the truck and the sheet)."""


@dataclass(frozen=True)
class ViewOptions:
    """Where the viewer listens and how long it waits for a browser."""

    host: str = "127.0.0.1"
    """127.0.0.1 (this machine only); any other address makes Studio listen on every interface."""
    port: int = 0
    """0: the first free port from 8080."""
    connect_timeout_s: float = 120.0
    """How long to wait for a browser to open the page; 0: do not wait."""

    def __post_init__(self) -> None:
        if isinstance(self.port, bool) or not isinstance(self.port, int) or not 0 <= self.port <= 65535:
            raise ValueError(f"--port: must be a port number in [0, 65535], got {self.port!r}")
        if not (math.isfinite(self.connect_timeout_s) and self.connect_timeout_s >= 0):
            raise ValueError(f"--connect-timeout: must be >= 0 s, got {self.connect_timeout_s!r}")

    @property
    def private(self) -> bool:
        return self.host in LOOPBACK_HOSTS


def _can_bind(host: str, port: int) -> Optional[str]:
    """None when ``(host, port)`` can be listened on, else the reason."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("127.0.0.1" if host == "localhost" else host, port))
        except OSError as err:
            return (err.strerror or str(err)).lower()
    return None


def check_port_free(host: str, port: int) -> None:
    """``ValueError`` when ``host`` is no address of this machine, or ``port`` is taken there (0 always passes:
    Studio picks a free one)."""
    reason = _can_bind(host, 0)
    if reason is not None:
        raise ValueError(f"--host {host}: cannot listen there ({reason}); name an address of this machine")
    reason = _can_bind(host, port) if port else None
    if reason is not None:
        raise ValueError(f"--port {port}: cannot listen there ({reason}); another viewer? "
                         "Pass another --port, or --port 0 for a free one")


class _Session(plugin.ViewerPlugin):
    """Viewer side: learns the bound port, notices the browser."""

    def __init__(self) -> None:
        self.started = threading.Event()
        self.browser = threading.Event()
        self.port = 0

    @messages.handler(priority=messages.Priority.LOWEST)
    def _on_model(self, _: messages.PostModelEvent) -> None:
        """The viewer serves the model (after Studio's banner and its line about the model)."""
        self.port = int(self.viewer.port)
        self.started.set()

    @messages.handler
    def _on_update(self, _: messages.UpdateEvent) -> None:
        """Studio runs UI frames only while a browser controls the page."""
        self.browser.set()


class _Controls(plugin.SimPlugin):
    """Sim side: the play, pause and seek requests of the page, in order."""

    def __init__(self) -> None:
        self.pending: list[PlaybackControl] = []

    @messages.handler
    def _on_control(self, event: PlaybackControl) -> None:
        self.pending.append(event)


class WebView:
    """One Studio web viewer showing ``model``; ``show`` streams a state, ``close`` stops it.

    >>> with WebView(physics.model.ptr, ViewOptions()) as view:   # doctest: +SKIP
    ...     view.wait_for_browser(); view.show(physics.data.ptr)
    """

    def __init__(self, model: mujoco.MjModel, options: ViewOptions = ViewOptions(), *, title: str = "twin") -> None:
        check_port_free(options.host, options.port)
        web_server.logger.setLevel(logging.WARNING)  # no line per browser that comes or goes
        self.options = options
        self._session, self._controls, self._panels = _Session(), _Controls(), TwinPanels()
        config = viewer_protocol.ViewerConfig(gfx="web", title=title, http_port=options.port,
                                              private=options.private, open_browser=False)
        self._handle = launch_web.launch(config, plugins=[self._session, self._panels, self._controls])
        self._data = mujoco.MjData(model)
        self._state = np.empty(mujoco.mj_stateSize(model, _STATE_SIG))
        self._next_stream_s = 0.0
        try:
            self._handle.set_model(model, data=self._data)
            self._wait_started()
        except BaseException:
            self.close()
            raise
        host = options.host if options.private or ":" not in options.host else f"[{options.host}]"
        self.url = f"http://{'127.0.0.1' if host == 'localhost' else host}:{self._session.port}/"

    def _wait_started(self) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self._session.started.wait(0.05):
            if not self._handle.is_running() or time.monotonic() > deadline:
                try:
                    self._handle.close()
                except Exception as err:  # Studio's viewer thread failed: say why, in one line
                    raise ValueError(f"the web viewer did not start: {str(err).splitlines()[0]}") from None
                raise ValueError(f"the web viewer did not start within {START_TIMEOUT_S:g} s")

    def announce(self) -> str:
        """The lines to print: the URL, and the warning when the viewer is reachable from elsewhere."""
        lines = [f"viewer: open {self.url} in a browser (nothing opens one here); Ctrl-C stops"]
        if not self.options.private:
            lines.append(f"warning: --host {self.options.host}: the viewer has no authentication and Studio listens "
                         f"on every interface: anyone who can reach port {self._session.port} sees the run")
        return "\n".join(lines)

    def wait_for_browser(self) -> None:
        """Return once a browser shows the page; ``ValueError`` after ``connect_timeout_s`` (0: no wait)."""
        timeout_s = self.options.connect_timeout_s
        if timeout_s == 0:
            return
        deadline = time.monotonic() + timeout_s
        while not self._session.browser.wait(0.1):
            self._handle.sync()  # the page loads the model and state meanwhile
            if time.monotonic() > deadline:
                raise ValueError(f"no browser opened {self.url} within {timeout_s:g} s (--connect-timeout); "
                                 "open it in a browser on this machine, or tunnel the port to yours")

    @property
    def running(self) -> bool:
        """False once Studio's viewer has stopped (its thread ended, or ``close``)."""
        return self._handle is not None and self._handle.is_running()

    def show(self, data: mujoco.MjData, panel: Optional[Callable[[], PanelSnapshot]] = None, *,
             force: bool = False) -> bool:
        """Stream ``data``'s state (and the panel ``panel()`` makes) unless one went out less than
        1/``MAX_STREAM_HZ`` s ago (``force`` sends anyway); whether it was sent. ``data`` is only read."""
        now = time.monotonic()
        if not force and now < self._next_stream_s:
            return False
        self._next_stream_s = now + 1.0 / MAX_STREAM_HZ
        if not self.running:
            return False
        model = self._handle.model
        mujoco.mj_getState(model, data, self._state, _STATE_SIG)
        mujoco.mj_setState(model, self._data, self._state, _STATE_SIG)
        if panel is not None:
            self._handle.send_to_viewer(panel())
        self._handle.sync()
        return True

    def controls(self) -> list[PlaybackControl]:
        """The page's play, pause and seek requests since the last call (``show`` reads them)."""
        pending, self._controls.pending = self._controls.pending, []
        return pending

    def close(self) -> None:
        """Stop the viewer (the page says it is disconnected); idempotent."""
        handle, self._handle = self._handle, None
        if handle is not None:
            try:
                handle.close()
            except Exception:  # noqa: BLE001  a failure of Studio's thread must not hide the run's outcome
                pass

    def __enter__(self) -> "WebView":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
