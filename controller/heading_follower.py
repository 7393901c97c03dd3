"""The report's controller with the heading-aware filter of Section VII: ``HeadingFollower``.

Control Steps 1-7 as in ``controller.follower.Follower`` (detection, Eq. 9-15; the steering law on the
filter's range and angle, Eq. 21), with ``controller.heading_tracker.HeadingTracker`` in place of the
Eq. 16-20 filter: it carries the leader's heading, speed and turn rate, updates from the ArUco marker
under the ball when ``controller.marker`` sees it, and predicts the truck's motion while it is out of
view, up to ``tracker.max_coast_s``. Run it with
``twin run left-turn --controller controller.heading_follower:make``.
"""
from __future__ import annotations

from typing import Any, Callable, Optional

import numpy as np

from controller.follower import Follower
from controller.heading_tracker import HeadingTracker, HeadingTrackerParams
from controller.interface import Command
from controller.lens import REFERENCE_LENS, Lens
from controller.params import Params, perception_lens, preset
from controller.perception import Detection

EXTRA_COLUMNS = ("leader_heading_deg", "leader_speed_mps", "leader_turn_rate_dps", "marker_seen")
"""The telemetry columns this controller adds: the filter's leader and whether the marker was seen."""


def marker_lens(params: Params) -> Lens:
    """The lens of ``params.perception.lens``; the 2019 camera's (``REFERENCE_LENS``) when it is ``"report"``."""
    return perception_lens(params.perception.lens) or REFERENCE_LENS


def marker_detector() -> Optional[Callable[..., Any]]:
    """``controller.marker.detect_marker``, or None where OpenCV cannot be imported; ``ValueError`` naming the
    version where its OpenCV has no aruco detector (``controller.marker.aruco_detector``)."""
    try:
        import cv2  # noqa: F401  (the marker's detector needs it)

        from controller.marker import aruco_detector, detect_marker
    except ImportError:
        return None
    aruco_detector()
    return detect_marker


class HeadingFollower(Follower):
    """``Follower`` with the heading-aware filter; a ``controller.interface.Controller``.

    Each step detects the ball and the marker, predicts both cars (the follower by its last duties),
    updates from what was seen and steers by Eq. 21 from the filter's range and angle. Its commands
    carry the ``Follower``'s record and the ``EXTRA_COLUMNS``.

    Args:
        params: the run's params (the perception, its lens, the filter's x_0, Eq. 20's angle noise, the
            coast limit, the motion of Eq. 5-8, the steering).
        heading: the heading filter's noises and prior.
        marker: look for the marker (when ``controller.marker`` is there).
        keep_mask: keep the ball's mask (Eq. 11) in the detection.
    """

    extra_columns = EXTRA_COLUMNS

    def __init__(self, params: Optional[Params] = None, *, heading: Optional[HeadingTrackerParams] = None,
                 marker: bool = True, keep_mask: bool = False) -> None:
        super().__init__(params, keep_mask=keep_mask)
        self.tracker = HeadingTracker(self.params.tracker, self.params.motion, heading)
        self._detect_marker = marker_detector() if marker else None
        self._lens = marker_lens(self.params) if self._detect_marker is not None else None

    def reset(self) -> None:
        """The ``Follower``'s reset; no marker seen."""
        super().reset()
        self._marker: Optional[Any] = None

    def step(self, frame: np.ndarray, t_s: float) -> Command:
        """One control step on an RGB uint8 frame captured at ``t_s`` seconds: the ball, the marker, the filter."""
        self._marker = None if self._detect_marker is None else self._detect_marker(frame, self._lens)
        command = super().step(frame, t_s)
        tracker = self.tracker
        return command._replace(columns={
            "leader_heading_deg": tracker.heading_deg, "leader_speed_mps": tracker.speed_mps,
            "leader_turn_rate_dps": tracker.turn_rate_dps, "marker_seen": self._marker is not None})

    def _filter(self, detection: Detection, t_s: float, t_last_s: Optional[float]) -> None:
        """The ``Follower``'s predict and ball update, then the marker's update when it was seen."""
        super()._filter(detection, t_s, t_last_s)
        if self._marker is not None:
            self.tracker.update_marker(self._marker.range_m, self._marker.bearing_deg, self._marker.heading_deg)


def make(params: Optional[Params] = None) -> HeadingFollower:
    """The factory of ``--controller controller.heading_follower:make``: a ``HeadingFollower`` on the run's params."""
    return HeadingFollower(params or preset("paper"))
