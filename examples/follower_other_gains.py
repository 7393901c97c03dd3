"""The built-in follower (Eq. 9-21) with other gains of the steering law (Eq. 21).

    twin run left-turn-2019 --controller examples/follower_other_gains.py:make
"""
from dataclasses import replace

from controller.follower import Follower
from controller.params import Params


def make(params: Params) -> Follower:
    """The run's params with a stronger steering gain alpha_s and a gentler throttle gain alpha_r."""
    steering = replace(params.steering, steer_gain=params.steering.steer_gain * 1.3,
                       throttle_gain_per_m=params.steering.throttle_gain_per_m * 0.8)
    return Follower(replace(params, steering=steering))
