"""The built-in follower, but the motors stop the moment the ball is out of sight (no coasting).

    follower-car run --dry-run --source data/real_runs/leftTurnKalman --controller examples/stop_when_lost.py:make
"""
import numpy as np

from controller import Command, Follower


class StopWhenLost:
    """``Follower`` for the frames that show the ball; (0, 0) and ``stop_reason = "lost"`` for the others."""

    def __init__(self, params) -> None:
        self.follower = Follower(params)

    def reset(self) -> None:
        self.follower.reset()

    def step(self, frame: np.ndarray, t_s: float) -> Command:
        command = self.follower.step(frame, t_s)
        if command.detection.visible:
            return Command(command.duty_left, command.duty_right, detection=command.detection,
                           columns={"kf_range_m": command.record.kf_range_m,
                                    "kf_angle_deg": command.record.kf_angle_deg})
        return Command(0.0, 0.0, detection=command.detection, columns={"stop_reason": "lost"})


def make(params) -> StopWhenLost:
    return StopWhenLost(params)
