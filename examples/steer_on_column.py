"""Proportional steering on the ball's image column:
``twin run circle --controller examples/steer_on_column.py:make``."""
import numpy as np

from controller import Command, detect


class SteerOnColumn:
    """Both wheels at ``throttle``; the wheel on the ball's side slowed in proportion to its offset."""

    def __init__(self, params, gain: float = 1.5, throttle: float = 0.6) -> None:
        self.params, self.gain, self.throttle = params, gain, throttle

    def reset(self) -> None:  # no state to forget
        pass
    def step(self, frame: np.ndarray, t_s: float) -> Command:
        ball = detect(frame, self.params)
        if not ball.visible:
            return Command(0.0, 0.0, columns={"offset": float("nan")})
        offset = (ball.x_px - (frame.shape[1] - 1) / 2) / (frame.shape[1] / 2)  # -1 left ... +1 right
        slow = self.throttle * max(0.0, 1.0 - self.gain * abs(offset))
        left, right = (self.throttle, slow) if offset > 0 else (slow, self.throttle)
        return Command(left, right, detection=ball, columns={"offset": offset})


def make(params) -> SteerOnColumn:
    return SteerOnColumn(params)
