"""Detection + duties -> state: the Kalman filter of Eq. 16-20 with the control vector of Eq. 5-8
(``controller.motion``).

Built on filterpy's ``KalmanFilter``: its ``F``, ``B``, ``H``, ``Q``, ``R``, ``P`` and ``x``
are the report's A, (identity for U), H, Q, R, P and x.
"""
from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import KalmanFilter

from controller.motion import control_vector
from controller.params import MotionParams, TrackerParams

H_MATRIX = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
"""Eq. 19: the state's range and angle are measured."""


def wrap_deg(angle_deg: float) -> float:
    """``angle_deg`` wrapped to (-180, 180]: the same direction, one turn at most.

    >>> wrap_deg(190.0), wrap_deg(-180.0), wrap_deg(37803.0)
    (-170.0, 180.0, 3.0)
    """
    if not math.isfinite(angle_deg):
        return angle_deg
    wrapped = math.fmod(angle_deg, 360.0)
    if wrapped > 180.0:
        wrapped -= 360.0
    elif wrapped <= -180.0:
        wrapped += 360.0
    return wrapped


def transition(dt_s: float) -> np.ndarray:
    """Eq. 3: the constant-rate 'coasting' matrix A for a step of ``dt_s`` seconds."""
    a = np.eye(4)
    a[0, 2] = a[1, 3] = dt_s
    return a


class Tracker:
    """Kalman filter on x = (range_m, angle_deg, range rate m/s, angle rate deg/s), Eq. 2.

    >>> from controller.params import TrackerParams, MotionParams
    >>> t = Tracker(TrackerParams(), MotionParams())
    >>> t.predict(0.1, 0.0, 0.0); t.update(0.8, 2.0, 0.16); round(t.range_m, 4)
    0.9996
    """

    def __init__(self, tracker: TrackerParams, motion: MotionParams) -> None:
        self.params = tracker
        self.motion = motion
        self.kf = KalmanFilter(dim_x=4, dim_z=2, dim_u=4)
        self.kf.H = H_MATRIX.copy()
        self.kf.Q = np.diag(tracker.q_diag).astype(float)
        self.kf.B = np.eye(4)
        self.reset()

    def reset(self) -> None:
        """Back to x_0 and P_0."""
        self.kf.x = np.array(self.params.x0, dtype=float)
        self.kf.P = np.diag(self.params.p0_diag).astype(float)

    def predict(self, dt_s: float, duty_left: float, duty_right: float) -> None:
        """Eq. 16: x = A x + U, P = A P A^T + Q, with U from the last commanded duties."""
        if self.params.apply_control:
            u = control_vector(dt_s, duty_left, duty_right, self.motion)
        else:
            u = np.zeros(4)
        self.kf.predict(u=u, F=transition(dt_s))
        self._tidy()

    def update(self, range_m: float, angle_deg: float, range_sigma_m: float) -> None:
        """Eq. 17 with R of Eq. 20 = diag(sigma_r, angle noise), the measurement z = (r, theta).

        The angle innovation is taken the short way round (within +-180 deg of the estimate).
        """
        r = np.diag([range_sigma_m, self.params.angle_noise_deg])
        near_angle_deg = self.angle_deg + wrap_deg(angle_deg - self.angle_deg)
        self.kf.update(np.array([range_m, near_angle_deg]), R=r)
        self._tidy()

    def _tidy(self) -> None:
        """P made exactly symmetric; the angle estimate wrapped to (-180, 180]."""
        p = self.kf.P
        self.kf.P = 0.5 * (p + p.T)
        self.kf.x[1] = wrap_deg(float(self.kf.x[1]))

    @property
    def state(self) -> np.ndarray:
        """A copy of x."""
        return np.array(self.kf.x, dtype=float).reshape(4)

    @property
    def covariance(self) -> np.ndarray:
        """A copy of P."""
        return np.array(self.kf.P, dtype=float)

    @property
    def range_m(self) -> float:
        return float(self.kf.x[0])

    @property
    def angle_deg(self) -> float:
        return float(self.kf.x[1])

    @property
    def range_rate_mps(self) -> float:
        return float(self.kf.x[2])

    @property
    def angle_rate_dps(self) -> float:
        return float(self.kf.x[3])

    @property
    def sigma_range_m(self) -> float:
        """One standard deviation of the range estimate, sqrt(P[0, 0])."""
        return math.sqrt(max(float(self.kf.P[0, 0]), 0.0))

    @property
    def sigma_angle_deg(self) -> float:
        """One standard deviation of the angle estimate, sqrt(P[1, 1])."""
        return math.sqrt(max(float(self.kf.P[1, 1]), 0.0))
