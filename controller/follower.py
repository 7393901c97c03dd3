"""One control step, the same for the twin and the car: frame in, duties and telemetry out.

``Follower.step(frame, t_s)`` runs Control Steps 1-7 of the report: detection
(Eq. 9-15), the Kalman filter (Eq. 16-20, with U of Eq. 5-8 from the previous
step's duties) and the steering law (Eq. 21).
"""
from __future__ import annotations

import math
from numbers import Real
from typing import Any, Optional

import numpy as np

from controller.interface import Command
from controller.params import Params, preset
from controller.perception import Detection, detect
from controller.steering import STOP, STOP_COAST_LIMIT, STOP_NO_BALL, Duties, steer, stop
from controller.telemetry import TelemetryRecord
from controller.tracker import Tracker

MAX_ABS_TIME_S = 1e12
"""Frame times beyond +-1e12 s (31,700 years) are refused: seconds since boot or since 1970 fit
with 0.1 ms to spare, and no step of the filter can overflow (Eq. 16 squares dt)."""


class Follower:
    """The car's brain, a ``controller.interface.Controller``.
    Feed it frames with their capture times; send its duties to the motors.

    With the filter on, every frame predicts and a visible ball updates; the law steers
    from the filter. Once the ball has been out of sight for longer than
    ``tracker.max_coast_s`` (since the last sighting, or the first frame before any), each
    step commands a stop and restarts the filter from x_0, P_0 until the ball is seen again
    (a gap between frames that long does the same). With the filter off, the raw measurement
    steers and a frame without one commands a stop; the filter then still runs on the visible frames alone (dt since
    the last visible one), as the 2019 car did for its log, but drives nothing.

    >>> import numpy as np
    >>> f = Follower(preset("paper"))
    >>> frame = np.zeros((60, 80, 3), np.uint8); frame[28:32, 38:42] = (255, 255, 0)
    >>> cmd = f.step(frame, 0.0)
    >>> cmd.record.visible, 0.0 <= cmd.duty_left <= 1.0
    (True, True)
    """

    def __init__(self, params: Optional[Params] = None, *, kalman: Optional[bool] = None,
                 keep_mask: bool = False) -> None:
        params = params or preset("paper")
        if kalman is not None:
            params = params.with_kalman(kalman)
        self.params = params
        self.keep_mask = keep_mask
        self.tracker = Tracker(params.tracker, params.motion)
        self.reset()

    @property
    def kalman_on(self) -> bool:
        return self.params.tracker.enabled

    def reset(self) -> None:
        """Forget everything: the filter back to x_0, P_0, the motors assumed stopped."""
        self.tracker.reset()
        self._frame = 0
        self._t_prev_s: Optional[float] = None
        self._t_filtered_s: Optional[float] = None
        self._t_seen_s: Optional[float] = None
        self._duties: Duties = STOP

    def step(self, frame: np.ndarray, t_s: float) -> Command:
        """One control step on an RGB uint8 frame captured at ``t_s`` seconds."""
        return self.step_detection(detect(frame, self.params, with_mask=self.keep_mask), t_s)

    def step_detection(self, detection: Detection, t_s: float) -> Command:
        """One control step on a detection made elsewhere (a replayed log, a test)."""
        t_s = self._check_time(t_s)
        if self._t_seen_s is None:
            self._t_seen_s = t_s
        if self.kalman_on:
            duties = self._steer_filtered(detection, t_s, blind_s=t_s - self._t_seen_s)
        elif detection.visible:
            self._filter(detection, t_s, self._t_filtered_s)
            duties = steer(detection.range_m, detection.angle_deg, self.params.steering)
        else:
            duties = stop(STOP_NO_BALL)
        record = self._record(detection, t_s, duties)
        self._t_prev_s = t_s
        if detection.visible:
            self._t_seen_s = t_s
        self._duties = duties
        self._frame += 1
        return Command(duties.duty_left, duties.duty_right, record, detection)

    def _steer_filtered(self, detection: Detection, t_s: float, blind_s: float) -> Duties:
        """Steps 6-7 with the filter on; blind for longer than ``max_coast_s``: a stop, the filter restarted."""
        if blind_s <= self.params.tracker.max_coast_s:
            self._filter(detection, t_s, self._t_prev_s)
        else:
            self.tracker.reset()
            self._filter(detection, t_s, None)  # as on the first frame
            if not detection.visible:
                return stop(STOP_COAST_LIMIT)
        return steer(self.tracker.range_m, self.tracker.angle_deg, self.params.steering)

    def _check_time(self, t_s: Any) -> float:
        """``t_s`` as a float; ``ValueError`` unless a real number within +-``MAX_ABS_TIME_S``, not before the last."""
        if isinstance(t_s, bool) or not isinstance(t_s, Real):
            raise ValueError(f"frame time must be a real number of seconds, got a {type(t_s).__name__}")
        try:
            t_s = float(t_s)
        except OverflowError:
            raise ValueError("frame time must be finite, got a number beyond a float's range") from None
        if not math.isfinite(t_s):
            raise ValueError(f"frame time must be finite, got {t_s!r}")
        if abs(t_s) > MAX_ABS_TIME_S:
            raise ValueError(f"frame time {t_s!r} s is beyond +-{MAX_ABS_TIME_S:g} s")
        if self._t_prev_s is not None and t_s < self._t_prev_s:
            raise ValueError(f"frame time went backwards: {t_s!r} s after {self._t_prev_s!r} s")
        return t_s

    def _filter(self, detection: Detection, t_s: float, t_last_s: Optional[float]) -> None:
        dt_s = 0.0 if t_last_s is None else t_s - t_last_s
        self.tracker.predict(dt_s, self._duties.duty_left, self._duties.duty_right)
        if detection.visible:
            self.tracker.update(detection.range_m, detection.angle_deg, detection.range_sigma_m)
        self._t_filtered_s = t_s

    def _record(self, d: Detection, t_s: float, duties: Duties) -> TelemetryRecord:
        tr = self.tracker
        return TelemetryRecord(
            t_s=t_s, frame=self._frame, visible=d.visible, x_px=d.x_px, area_px=d.area_px,
            range_m=d.range_m, angle_deg=d.angle_deg,
            kf_range_m=tr.range_m, kf_angle_deg=tr.angle_deg,
            kf_range_rate=tr.range_rate_mps, kf_angle_rate=tr.angle_rate_dps,
            kf_sigma_range_m=tr.sigma_range_m, kf_sigma_angle_deg=tr.sigma_angle_deg,
            duty_left=duties.duty_left, duty_right=duties.duty_right, kalman_on=self.kalman_on,
            y_px=d.y_px, area_pct=d.area_pct, range_sigma_m=d.range_sigma_m, peak_score=d.peak_score,
            coasting=self.kalman_on and not d.visible,
            throttle_duty=duties.throttle_duty, command_angle_deg=duties.command_angle_deg,
            stop_reason=duties.stop_reason,
        )
