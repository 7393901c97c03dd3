"""The car's main loop: one controller step per camera frame (``controller.safety_layer``), the duties to the L293D.

A *drive* runs from a start of the controller to its stop. Each drive gets a fresh
``Follower`` and, with a log folder, its own run folder. A drive ends when the recorded
run ends, on a press of start/stop, on a long press of shutdown, on SIGINT / SIGTERM, or
on a safe stop: any exception in the loop, a duty outside [0, 1] or NaN, a controller
state that is not finite, or no frame for ``watchdog_s``. A coast stop (the ball out of
sight for longer than ``tracker.max_coast_s``) is no fault: the motors stop, both turn
signals light, and the drive goes on when the ball is seen again.
A safe stop turns both PWM outputs to 0 at once (the watchdog from its
own thread, the rest in the loop's ``except``), lights the error LED and logs why.
"""
from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Callable, Optional

from controller.car.camera import FrameSource, SourceEnded
from controller.car.drive import DutyOutOfRange
from controller.car.recorder import RunRecorder, new_run_dir
from controller.car.safety import SafeStopped, SafetyGuard, StopSignal, Watchdog, signals_raise_stop
from controller.interface import Controller
from controller.params import Params
from controller.safety_layer import SafeController

log = logging.getLogger("controller.car")


class Car:
    """Camera frames in, duties out, through the ``SafetyGuard``.

    ``run`` drives until the source ends, a signal, a long press of shutdown or, unless
    ``wait_for_start``, the end of the first drive. With ``wait_for_start`` (the service)
    every drive starts on a press of start/stop and the car waits again after it ends.
    ``run`` returns 1 when a drive's safe stop ended the run (not a signal, not the
    shutdown button), else 0. Call it from the main thread so that SIGINT and SIGTERM reach the loop.
    """

    def __init__(self, source: FrameSource, guard: SafetyGuard, make_follower: Callable[[], Controller], *,
                 watchdog_s: float = 0.5, log_dir: Optional[str | Path] = None, save_frames: bool = False,
                 wait_for_start: bool = False, shutdown: Optional[Callable[[], None]] = None,
                 params: Optional[Params] = None, controller_name: str = "") -> None:
        self.source = source
        self.guard = guard
        self.make_follower = make_follower
        self.params = params
        """The safety layer's and the run folder's params; the controller's own ``params`` when None."""
        self.controller_name = controller_name
        self.log_dir = log_dir
        self.save_frames = save_frames
        self.wait_for_start = wait_for_start
        self.shutdown = shutdown
        self.run_dirs: list[Path] = []
        self.watchdog_s = watchdog_s
        self._watchdog: Optional[Watchdog] = None
        self._in_drive = False
        self._start = threading.Event()
        self._stop = threading.Event()
        self._quit: Optional[str] = None
        guard.panel.when_start_stop = self._on_start_stop
        guard.panel.when_shutdown = self._on_shutdown

    def run(self) -> int:
        """Drive until done; the exit status."""
        fault: Optional[str] = None
        self._watchdog = Watchdog(self.watchdog_s, self._on_silence)
        with signals_raise_stop():
            self.guard.panel.ready.on()
            log.info("ready")
            try:
                while self._quit is None:
                    if self.wait_for_start and not self._wait_for_start():
                        break
                    fault = self._drive()
                    if not self.wait_for_start:
                        break
            except StopSignal as sig:  # between drives
                self._on_signal(sig)
            finally:
                self.guard.halt()
                self._watchdog.close()
                self.guard.panel.ready.off()
        if self._quit == "shutdown" and self.shutdown is not None:
            self.shutdown()
        return 1 if fault is not None and self._quit is None else 0

    def _wait_for_start(self) -> bool:
        log.info("waiting for the start/stop button")
        while not self._start.wait(0.2):
            if self._quit is not None:
                return False
        self._start.clear()
        return self._quit is None

    def _drive(self) -> Optional[str]:
        """One drive; the reason of its safe stop, or None."""
        controller = self.make_follower()
        params = self.params or controller.params
        recorder = None
        if self.log_dir is not None:
            recorder = RunRecorder(new_run_dir(self.log_dir), save_frames=self.save_frames, params=params)
            self.run_dirs.append(recorder.run_dir)
            log.info("logging to %s", recorder.run_dir)
        self._stop.clear()
        self._in_drive = True
        self.guard.arm()
        safe = SafeController(controller, params, name=self.controller_name, on_fault=self.guard.trip)
        self._watchdog.arm()
        frames, t_start = 0, time.monotonic()
        try:
            while not self._stop.is_set() and self._quit is None:
                frame = self.source.read()
                self._watchdog.feed()
                cmd = safe.step(frame.rgb, frame.t_s)  # a fault of the controller trips the guard in there
                if safe.fault is None:
                    self.guard.command(cmd.duty_left, cmd.duty_right, cmd.record.stop_reason)
                if recorder is not None:
                    recorder.write(frame.rgb, cmd.record, cmd.columns)
                frames += 1
                if safe.fault is not None:
                    break
        except SourceEnded as end:
            self._quit = "end of source"
            self.guard.halt(str(end))
        except (SafeStopped, DutyOutOfRange):
            pass  # the guard stopped the motors already (watchdog, button, bad duty) and said why
        except StopSignal as sig:
            self._on_signal(sig)
        except Exception as err:  # a safe stop is an outcome: one ERROR line, the traceback at DEBUG level only
            log.debug("the drive's loop raised", exc_info=err)
            self.guard.trip(f"{type(err).__name__}: {err}")
        finally:
            self._watchdog.disarm()
            self._in_drive = False
            self.guard.halt()
            if recorder is not None:
                recorder.close()
            elapsed_s = time.monotonic() - t_start
            log.info("drive over: %d frames in %.2f s (%.1f Hz)", frames, elapsed_s,
                     frames / elapsed_s if elapsed_s > 0 else 0.0)
        return self.guard.fault

    def _on_signal(self, sig: StopSignal) -> None:
        self._quit = str(sig)
        self.guard.trip(f"{sig} received")

    def _on_silence(self, silence_s: float) -> None:
        self.guard.trip(f"no camera frame for {silence_s:.2f} s (watchdog {self.watchdog_s} s)")

    def _on_start_stop(self) -> None:
        if self._in_drive:
            self._stop.set()
            self.guard.halt("start/stop button")
        else:
            self._start.set()

    def _on_shutdown(self) -> None:
        self._quit = "shutdown"
        self._stop.set()
        self.guard.halt("shutdown button held")
