"""Safe stop: the one gate to the motors, the frame watchdog, and signals turned into exceptions.

Every way the car can stop goes through ``SafetyGuard``: the motors first (both PWM
outputs to 0, under a lock, latched so that no later command gets through), then the
LEDs, then the log line that says why.
"""
from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from typing import Callable, Iterator, Optional

from controller.car.drive import DutyOutOfRange, L293DDrive
from controller.car.panel import Panel
from controller.steering import STOP_COAST_LIMIT, STOP_NOT_FINITE

log = logging.getLogger("controller.car")


class SafeStopped(RuntimeError):
    """The guard is not armed (a safe stop or a halt happened): the motors stay off."""


class StopSignal(BaseException):
    """SIGINT or SIGTERM arrived; raised in the main thread wherever it was."""


class SafetyGuard:
    """The only writer of the motors, the turn signals and the active and error LEDs.

    ``arm`` lets commands through and lights *active*; ``command`` sends duties and the
    turn signals (both lit while a coast stop waits for the ball); ``trip(reason)`` is a
    safe stop (motors off, latched, *error* lit, the reason logged); ``halt`` stops without
    a fault. Thread-safe: the watchdog and the buttons call it from their threads.
    """

    def __init__(self, drive: L293DDrive, panel: Panel) -> None:
        self.drive = drive
        self.panel = panel
        self._lock = threading.Lock()
        self._armed = False
        self._fault: Optional[str] = None
        self._searching = False

    @property
    def fault(self) -> Optional[str]:
        """Why the last safe stop since ``arm`` happened, or None."""
        return self._fault

    def arm(self) -> None:
        """Let commands through: clears the fault and the error LED, lights *active*."""
        with self._lock:
            self._fault = None
            self._armed = True
            self._searching = False
            self.panel.error.off()
            self.panel.active.on()

    def command(self, duty_left: float, duty_right: float, stop_reason: str = "") -> None:
        """Send the duties and the turn signals; raises ``SafeStopped`` when not armed.

        A duty outside [0, 1] or NaN trips the guard and raises ``DutyOutOfRange``. The step's
        ``stop_reason`` (``controller.steering.STOP_*``): ``not_finite`` (the controller's state
        is NaN or infinite) trips the guard and raises ``SafeStopped``; ``coast_limit`` (the
        ball out of sight too long) sends the stop and lights both turn signals until the
        ball is seen again, logging the start and the end of the wait.
        """
        with self._lock:
            if not self._armed:
                raise SafeStopped(self._fault or "the controller is stopped")
            if stop_reason == STOP_NOT_FINITE:
                reason = "the controller's estimate is not finite (NaN or inf)"
                self._stop(reason, fault=True)
                raise SafeStopped(reason)
            try:
                self.drive.set_duties(duty_left, duty_right)
            except DutyOutOfRange as err:
                self._stop(f"bad duty: {err}", fault=True)
                raise
            searching = stop_reason == STOP_COAST_LIMIT
            if searching != self._searching:
                self._searching = searching
                log.warning("ball out of sight too long: motors stopped until it is seen again" if searching
                            else "ball seen again: driving")
            if searching:
                self.panel.show_search()
            else:
                self.panel.show_turn(duty_left, duty_right)

    def trip(self, reason: str, *, exc_info: Optional[BaseException] = None) -> None:
        """Safe stop: motors off and latched, *error* lit, ``reason`` logged."""
        with self._lock:
            self._stop(reason, fault=True, exc_info=exc_info)

    def halt(self, reason: Optional[str] = None) -> None:
        """Motors off and latched without a fault (a button, the end of a recorded run)."""
        with self._lock:
            self._stop(reason, fault=False)

    def _stop(self, reason: Optional[str], *, fault: bool, exc_info: Optional[BaseException] = None) -> None:
        self.drive.stop()
        self._armed = False
        self.panel.active.off()
        self.panel.clear_turn()
        if fault:
            self.panel.error.on()
            self._fault = self._fault or reason
            log.error("safe stop: %s; motors off", reason, exc_info=exc_info)
        elif reason:
            log.info("stopped: %s; motors off", reason)


class Watchdog:
    """Calls ``on_timeout(silence_s)`` once when, while armed, no ``feed`` came for ``timeout_s``.

    One daemon thread sleeps until the deadline; ``feed`` only moves the deadline.
    ``on_timeout`` runs with the watchdog's lock held, so once ``disarm`` has returned no
    timeout can fire late (it must not call ``arm``, ``disarm`` or ``close`` itself).
    """

    def __init__(self, timeout_s: float, on_timeout: Callable[[float], None]) -> None:
        self.timeout_s = timeout_s
        self._on_timeout = on_timeout
        self._cond = threading.Condition()
        self._armed = False
        self._closed = False
        self._last_s = 0.0
        self._thread = threading.Thread(target=self._watch, name="frame-watchdog", daemon=True)
        self._thread.start()

    def arm(self) -> None:
        """Start watching; the first frame is due within ``timeout_s``."""
        with self._cond:
            self._last_s = time.monotonic()
            self._armed = True
            self._cond.notify()

    def feed(self) -> None:
        """A frame came."""
        self._last_s = time.monotonic()

    def disarm(self) -> None:
        with self._cond:
            self._armed = False

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join()

    def _watch(self) -> None:
        with self._cond:
            while (silence_s := self._due()) is not None:
                self._on_timeout(silence_s)

    def _due(self) -> Optional[float]:
        """Wait, holding the condition, until a timeout is due: the silence, or None once closed."""
        while not self._closed:
            if not self._armed:
                self._cond.wait()
                continue
            silence_s = time.monotonic() - self._last_s
            if silence_s >= self.timeout_s:
                self._armed = False
                return silence_s
            self._cond.wait(self.timeout_s - silence_s)
        return None


@contextlib.contextmanager
def signals_raise_stop() -> Iterator[None]:
    """While inside, the first SIGINT or SIGTERM raises ``StopSignal`` in the main thread.

    Later ones are ignored so that the clean-up (motors off, frames saved) is not cut
    short. Outside the main thread, where Python cannot install handlers, it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired: list[int] = []

    def handler(signum: int, frame: object) -> None:
        if not fired:
            fired.append(signum)
            raise StopSignal(signal.Signals(signum).name)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
