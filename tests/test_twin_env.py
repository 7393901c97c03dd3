"""twin/env.py and twin/sweep/gym_env.py: the conformance checks, the same bytes as twin run, the options."""
import dataclasses
import functools
import math

import dm_env
import gymnasium
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils
from gymnasium.utils.env_checker import check_env

import twin.env  # noqa: F401  (registers FollowerTwin-v0)
from controller.follower import Follower
from controller.params import preset
from controller.steering import STOP_NOT_FINITE
from twin.env import FollowerTwinEnvironment
from twin.run import RunConfig, run
from twin.scenario.catalog import get_scenario
from twin.sweep.gym_env import FollowerTwinEnv
from twin.sweep.run_axes import apply_axes

SHORT = RunConfig(get_scenario("circle"), preset("paper"), duration_s=0.6)


class DmEnvConformance(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own contract, with an action sequence that reaches the end of an episode (0.6 s: ~9 frames)."""

    def make_object_under_test(self):
        return FollowerTwinEnvironment(SHORT)

    def make_action_sequence(self):
        for i in range(24):
            yield np.array([0.4, 0.6 if i % 2 else 0.2])


def test_gymnasium_check_env_passes():
    env = FollowerTwinEnv("circle", duration_s=0.6, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def _follow(env: FollowerTwinEnvironment, follower: Follower) -> int:
    step, frames = env.reset(), 0
    while not step.last():
        step = env.step(follower.step(step.observation["frame"], float(step.observation["t_s"])))
        frames += 1
    return frames


@pytest.mark.parametrize("settings", [{}, {"fault.drop_probability": 0.2}])
def test_the_follower_through_the_env_writes_twin_runs_bytes(tmp_path, settings):
    config = apply_axes(dataclasses.replace(SHORT, duration_s=2.0, seed=3), settings)
    run(config, tmp_path / "run")
    env = FollowerTwinEnvironment(config, telemetry_dir=tmp_path / "env")
    frames = _follow(env, Follower(config.params))
    env.close()
    expected = (tmp_path / "run" / "telemetry.csv").read_bytes()
    assert (tmp_path / "env" / "telemetry.csv").read_bytes() == expected
    assert frames == expected.count(b"\n") - 1 > 10


def test_reset_with_a_seed_is_deterministic_and_randomises_the_world():
    env = gymnasium.make("FollowerTwin-v0", scenario="left-turn-2019", duration_s=0.5,
                         randomize={"scene.light_level": [0.6, 1.2], "camera.latency_s": [0.05, 0.2]})
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert np.array_equal(a["frame"], b["frame"]) and a["t_s"] == b["t_s"]
    assert not np.array_equal(a["frame"], c["frame"])
    inner = env.unwrapped
    assert inner.configure(7).look.light_level != inner.configure(8).look.light_level
    env.close()


def test_steps_follow_the_cameras_clock_with_drops():
    """One step per delivered frame, at twin run's capture times: jittered, and longer where frames drop."""
    env = FollowerTwinEnv("circle", duration_s=2.0, settings={"fault.drop_probability": 0.4}, lost_after_s=None)
    obs, _ = env.reset(seed=1)
    times, truncated = [float(obs["t_s"])], False
    while not truncated:
        obs, _, terminated, truncated, _ = env.step(np.array([0.3, 0.3]))
        assert not terminated
        times.append(float(obs["t_s"]))
    times = times[:-1]  # the last step repeats the last frame: no later one exists
    expected = run(env.configure(1)).columns["t_s"]
    assert times == list(expected)
    gaps = np.diff(times)
    assert gaps.min() > 0 and gaps.max() > 1.8 / env.configure(1).camera.rate_hz, "a dropped frame"
    env.close()


def test_reward_truth_and_termination():
    env = FollowerTwinEnv("circle", duration_s=5.0, lost_after_s=0.5)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.array([0.0, 0.0]))
    r_d = preset("paper").steering.desired_range_m
    expected = max(0.0, 1 - abs(info["true_range_m"] - r_d) / r_d) if info["record"].visible else 0.0
    assert reward == pytest.approx(expected) and not (terminated or truncated)
    assert {"true_range_m", "true_angle_deg", "follower_x_m", "leader_yaw_deg"} <= set(info)
    for _ in range(200):  # spin on the spot: the ball leaves the frame and the episode ends
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated and not info["record"].visible and reward == 0.0
    env.close()


def test_a_nan_action_is_a_safe_stop_that_ends_the_episode():
    env = FollowerTwinEnvironment(SHORT)
    env.reset()
    step = env.step(np.array([math.nan, 0.5]))
    assert step.last() and step.discount == 0.0
    assert env.extras["record"].stop_reason == STOP_NOT_FINITE and "not finite" in env.extras["fault"]
    assert env.step(np.array([0.5, 0.5])).first(), "the next step starts a new episode"
    env.close()


def test_render_gives_the_onboard_frame():
    env = FollowerTwinEnv("circle", duration_s=0.5, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert np.array_equal(env.render(), obs["frame"]) and env.render().dtype == np.uint8
    env.close()


def test_async_vector_env_with_two_workers():
    make = functools.partial(gymnasium.make, "twin.env:FollowerTwin-v0", scenario="circle", duration_s=0.5)
    envs = gymnasium.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, _ = envs.reset(seed=[0, 1])
        assert obs["frame"].shape == (2, 60, 80, 3)
        obs, reward, *_ = envs.step(np.full((2, 2), 0.4))
        assert reward.shape == (2,) and obs["t_s"].shape == (2,)
        assert not np.array_equal(obs["frame"][0], obs["frame"][1]), "two seeds, two noise draws"
    finally:
        envs.close()


def test_the_first_step_type_is_first():
    env = FollowerTwinEnvironment(SHORT)
    assert env.step(np.array([0.1, 0.1])).step_type is dm_env.StepType.FIRST
    env.close()


def test_gymnasium_make_works_in_a_fresh_process_without_mujoco_gl():
    """A user's script: no MUJOCO_GL set, ``import twin.env`` first; the env still renders its frames."""
    import os
    import subprocess
    import sys

    script = ("import gymnasium, numpy, twin.env\n"
              "env = gymnasium.make('FollowerTwin-v0', scenario='circle', duration_s=1.0)\n"
              "frame = env.reset(seed=0)[0]['frame']\n"
              "print(frame.shape, int(frame.max()) > 0)\n")
    child_env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=child_env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "(60, 80, 3) True"
