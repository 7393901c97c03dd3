"""The twin as a dm_env environment, dm_control style: a ``FollowTask`` on the closed loop of ``twin.run``.

One ``step`` per camera frame, at the camera's own times (rate, jitter, latency and dropped frames as
in ``twin run``): the action is the two duties for the frame last observed, the observation the next
frame and its capture time. The duties pass the same safety layer as every controller's
(``controller.safety_layer``), and the episode is ``twin.run.Episode``, the loop of ``twin run`` itself.

>>> from twin.scenario.catalog import get_scenario
>>> env = FollowerTwinEnvironment(RunConfig(get_scenario("circle"), duration_s=1.0))
>>> step = env.reset(); step.observation["frame"].shape, env.action_spec().shape
((60, 80, 3), (2,))
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Optional, Union

import dm_env
import numpy as np
from dm_env import specs

from controller.interface import Command
from controller.loader import ControllerSpec
from controller.telemetry import TelemetryRecord
from twin.sim.gl import choose_backend

choose_backend()  # often a script's first import: MuJoCo's OpenGL is chosen before twin.run loads MuJoCo

from twin.run import Episode, RunConfig  # noqa: E402
from twin.sim.limits import MAX_DURATION_S  # noqa: E402

ACTIONS = ControllerSpec("the environment's actions", None, None)
"""The controller of an environment's episode, as the safety layer's line names it."""


class FollowTask:
    """The report's goal: keep the ball in view and hold r_d.

    Reward per frame: 0 when this frame does not show the ball, else 1 - |r - r_d| / r_d (floored
    at 0, r the true range). Termination (discount 0): the safety layer's stop, or no ball for
    longer than ``lost_after_s`` (None: never). The end of the scenario's time truncates (discount 1).
    """

    def __init__(self, desired_range_m: float, frame_shape: tuple[int, int], *,
                 lost_after_s: Optional[float] = None) -> None:
        self.desired_range_m = desired_range_m
        self.frame_shape = frame_shape
        self.lost_after_s = lost_after_s

    def observation_spec(self) -> dict[str, specs.Array]:
        return {"frame": specs.BoundedArray((*self.frame_shape, 3), np.uint8, 0, 255, name="frame"),
                "t_s": specs.BoundedArray((), np.float64, 0.0, MAX_DURATION_S, name="t_s")}

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((2,), np.float64, 0.0, 1.0, name="duties")

    def get_reward(self, record: TelemetryRecord, truth: dict) -> float:
        if not record.visible:
            return 0.0
        error_m = abs(truth["true_range_m"] - self.desired_range_m)
        return max(0.0, 1.0 - error_m / self.desired_range_m)

    def get_termination(self, episode: Episode) -> Optional[float]:
        """0.0 when the episode ends here (a safe stop, the ball lost too long), else None."""
        if episode.safe.fault is not None:
            return 0.0
        if self.lost_after_s is not None and episode.blind_s > self.lost_after_s:
            return 0.0
        return None


class _Slot:
    """The controller behind the safety layer in an environment: it replies with the action given."""

    def __init__(self) -> None:
        self.action: Any = None

    def reset(self) -> None:
        self.action = None

    def step(self, frame: np.ndarray, t_s: float) -> Any:
        if hasattr(self.action, "duty_left"):  # a Command: the safety layer reads it as it is
            return self.action
        duties = np.asarray(self.action, dtype=np.float64).reshape(-1)
        return Command(float(duties[0]), float(duties[1])) if duties.size == 2 else self.action


Configure = Callable[[int], RunConfig]
"""An episode's seed -> its run (a randomised world, ``twin.sweep.gym_env``)."""


class FollowerTwinEnvironment(dm_env.Environment):
    """The closed loop with the duties as the action (a ``Command`` also: its record goes to the telemetry).

    Args:
        config: the run of every episode (its seed the first episode's), or a function of the seed.
        seed: the first episode's seed when ``config`` is a function; each ``reset`` takes the next.
        telemetry_dir: write each episode's telemetry.csv there, the bytes ``twin run`` writes.
        lost_after_s: end an episode when the ball has been out of sight this long (None: never).
    """

    def __init__(self, config: Union[RunConfig, Configure], *, seed: Optional[int] = None,
                 telemetry_dir: Optional[Path] = None, lost_after_s: Optional[float] = None) -> None:
        if isinstance(config, RunConfig):
            first = config
            self._configure: Configure = lambda s: replace(first, seed=s)
            seed = config.seed if seed is None else seed
        else:
            self._configure = config
            first = config(0 if seed is None else seed)
        self._seed = 0 if seed is None else seed
        self.telemetry_dir = telemetry_dir
        self._task = FollowTask(first.params.steering.desired_range_m, (first.camera.height_px, first.camera.width_px),
                                lost_after_s=lost_after_s)
        self._slot = _Slot()
        self._episode: Optional[Episode] = None
        self._frame: Optional[tuple[float, np.ndarray]] = None
        self.extras: dict[str, Any] = {}
        """The last step's truth (ranges, angles, poses), its telemetry record and the safety layer's fault."""

    @property
    def task(self) -> FollowTask:
        return self._task

    @property
    def episode(self) -> Optional[Episode]:
        return self._episode

    def seed(self, seed: int) -> None:
        """The next ``reset`` runs this seed (then seed + 1, ...)."""
        self._seed = int(seed)

    def reset(self) -> dm_env.TimeStep:
        self.close()
        config = self._configure(self._seed)
        if self.telemetry_dir is not None:
            Path(self.telemetry_dir).mkdir(parents=True, exist_ok=True)
        self._seed += 1
        telemetry = None if self.telemetry_dir is None else Path(self.telemetry_dir) / "telemetry.csv"
        self._episode = Episode(config, (self._slot, ACTIONS), telemetry_path=telemetry)
        self._task.desired_range_m = config.params.steering.desired_range_m
        self._frame = self._episode.next_frame()
        if self._frame is None:
            raise ValueError(f"duration_s: {config.run_duration_s!r} s is shorter than the first frame interval")
        self.extras = {}
        return dm_env.restart(self._observation())

    def step(self, action: Any) -> dm_env.TimeStep:
        if self._episode is None:  # fresh, or after the last step
            return self.reset()
        self._slot.action = action
        command, truth = self._episode.respond(*self._frame)
        reward = self._task.get_reward(command.record, truth)
        self.extras = {**truth, "record": command.record, "fault": self._episode.safe.fault}
        discount = self._task.get_termination(self._episode)
        following = None if discount is not None else self._episode.next_frame()
        if following is not None:
            self._frame = following
            return dm_env.transition(reward, self._observation())
        observation = self._observation()  # the last frame again: no later one exists
        self.close()
        if discount is None:
            return dm_env.truncation(reward, observation)
        return dm_env.termination(reward, observation)

    def _observation(self) -> dict[str, np.ndarray]:
        t_s, image = self._frame
        return {"frame": np.array(image, np.uint8), "t_s": np.array(t_s, np.float64)}

    def observation_spec(self) -> dict[str, specs.Array]:
        return self._task.observation_spec()

    def action_spec(self) -> specs.BoundedArray:
        return self._task.action_spec()

    def render(self) -> Optional[np.ndarray]:
        """The frame last observed (RGB uint8), or None before the first ``reset``."""
        return None if self._frame is None else np.array(self._frame[1], np.uint8)

    def close(self) -> None:
        if self._episode is not None:
            self._episode.close()
            self._episode = None



def _register() -> None:
    """``FollowerTwin-v0`` in gymnasium's registry (``twin.sweep.gym_env``: a sweep's options for each episode)."""
    import gymnasium

    if "FollowerTwin-v0" not in gymnasium.registry:
        gymnasium.register("FollowerTwin-v0", entry_point="twin.sweep.gym_env:FollowerTwinEnv")


_register()
