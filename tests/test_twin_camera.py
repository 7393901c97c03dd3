"""twin/sim/onboard_camera.py: frame timing, the 50 degree view of Eq. 13,
exposure, and frames like the recorded ones."""
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from controller.params import preset
from controller.perception import detect
from tests.conftest import REPO
from twin.sim.onboard_camera import CameraConfig, FrameClock, OnboardCamera
from twin.sim.physics import Pose2D, TwinPhysics, is_shared_model
from twin.sim.world import WorldOptions

PAPER = preset("paper")


@pytest.fixture(scope="module")
def physics() -> TwinPhysics:
    return TwinPhysics.from_world()


@pytest.fixture(scope="module")
def camera(physics):
    cam = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    yield cam
    cam.close()


def _look(physics: TwinPhysics, camera: OnboardCamera, at: Pose2D, range_m: float,
          angle_deg: float = 0.0, frames: int = 2) -> np.ndarray:
    """Follower at ``at``; the ball ``range_m`` ahead of the camera (on the floor plan) at ``angle_deg``, clockwise."""
    physics.reset()
    physics.place_follower(at)
    physics.place_leader(Pose2D(0.0, 0.0, at.yaw_deg))
    physics.sync_kinematics()
    ball_offset = physics.ball_position()[:2]  # from the truck's origin
    bearing = math.radians(at.yaw_deg - angle_deg)
    target = physics.camera_position()[:2] + range_m * np.array([math.cos(bearing), math.sin(bearing)])
    physics.place_leader(Pose2D(*(target - ball_offset), at.yaw_deg))
    physics.sync_kinematics()
    camera.reset()
    for _ in range(frames):
        frame = camera.capture(physics.data.ptr, 0.1)
    return frame


def test_frames_are_80x60_rgb_and_reproducible(physics):
    frames = []
    for _ in range(2):
        cam = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(7))
        frames.append(_look(physics, cam, Pose2D(0, 0, 180), 0.8))
        cam.close()
    assert frames[0].shape == (60, 80, 3) and frames[0].dtype == np.uint8
    assert frames[0].tobytes() == frames[1].tobytes()


def test_a_closed_camera_hands_its_renderer_to_the_next_one_and_frames_stay_the_same(physics):
    first = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(7))
    renderer = first._renderer
    frame = _look(physics, first, Pose2D(0, 0, 180), 0.8)
    first.close()
    other = TwinPhysics.from_world(WorldOptions(ball="green"))  # another model: a renderer of its own
    stranger = OnboardCamera(other.model.ptr, CameraConfig(), np.random.default_rng(7))
    second = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(7))
    assert second._renderer is renderer and stranger._renderer is not renderer
    assert _look(physics, second, Pose2D(0, 0, 180), 0.8).tobytes() == frame.tobytes()
    second.close()
    stranger.close()


def test_frame_clock_has_the_rate_and_jitter():
    clock = FrameClock(10.0, 0.02, np.random.default_rng(1))
    times = np.array([clock.next_s() for _ in range(2000)])
    intervals = np.diff(times)
    assert intervals.mean() == pytest.approx(0.1, rel=0.01)
    assert intervals.std() == pytest.approx(0.02, rel=0.1)
    assert intervals.min() >= 0.05 - 1e-9


@pytest.mark.parametrize("angle_deg", [-25.0, -12.0, 0.0, 10.0, 17.0])
def test_azimuth_follows_eq_13(physics, camera, angle_deg):
    frame = _look(physics, camera, Pose2D(0, 0, 180), 0.7, angle_deg)
    d = detect(frame, preset("flown2019"))
    assert d.visible
    assert d.angle_deg == pytest.approx(physics.true_range_angle()[1], abs=1.5)


@pytest.mark.parametrize("range_m", [0.3, 0.5, 1.0, 1.5])
@pytest.mark.parametrize("heading_deg", [0, 90, 180, 270])
def test_ball_passes_the_2019_threshold_from_30_cm_to_1_5_m(physics, camera, range_m, heading_deg):
    frame = _look(physics, camera, Pose2D(0, 0, heading_deg), range_m)
    d = detect(frame, PAPER)
    assert d.visible and d.peak_score >= 0.2  # Eq. 10, p_min = 0.2


def test_range_from_the_area_is_near_the_truth(physics, camera):
    ratios = []
    for heading in (0, 90, 180, 270):
        for range_m in (0.5, 0.8, 1.2):
            d = detect(_look(physics, camera, Pose2D(0, 0, heading), range_m), PAPER)
            ratios.append(d.range_m / physics.true_range_angle()[0])
    assert np.median(ratios) == pytest.approx(1.0, abs=0.15)  # Eq. 14 with 0.59 m


def test_frames_look_like_the_recorded_ones(physics, camera):
    """Recorded: image mean 88-118, floor 57-84, ball (120-150, 145-175, 11-16)."""
    means, floors, balls = [], [], []
    for place in (Pose2D(0, 0, 0), Pose2D(-1, 0.5, 0)):
        for heading in range(0, 360, 45):
            for range_m in (0.5, 0.8, 1.2):
                frame = _look(physics, camera, place._replace(yaw_deg=heading), range_m)
                d = detect(frame, PAPER, with_mask=True)
                means.append(frame.mean())
                floors.append(frame[50:].mean())
                if d.visible:
                    balls.append(np.median(frame[d.mask], axis=0))
    assert 88 <= np.median(means) <= 118
    assert 57 <= np.median(floors) <= 84
    ball = np.median(balls, axis=0)
    assert 110 <= ball[0] <= 150 and 135 <= ball[1] <= 175 and 8 <= ball[2] <= 16


@pytest.fixture
def window_alpha(physics):
    """Set the window's alpha (0 hides it, the wall shows); restored afterwards."""
    rgba = physics.model.ptr.geom("window").rgba
    saved = rgba.copy()
    yield lambda alpha: rgba.__setitem__(3, alpha)
    rgba[:] = saved


def test_in_the_recorded_runs_light_the_window_leaves_the_ball_as_it_was(physics, camera, window_alpha):
    """The real leftTurnKalman ball: green 154 with the window in view, 152 without (the car's mask, >= 20 px):
    the room metered below the exposure's target at the camera's longest exposure, so it stayed there."""
    facing_window = Pose2D(0, 0.6, 0)
    window_alpha(0.0)
    without = _look(physics, camera, facing_window, 0.8, frames=3)
    gain_without = camera.exposure.gain
    window_alpha(1.0)
    with_window = _look(physics, camera, facing_window, 0.8, frames=3)
    assert (without.min(axis=2) >= 230).mean() < 0.005
    assert 0.02 <= (with_window.min(axis=2) >= 230).mean() <= 0.06  # recorded: 2-6 %
    assert gain_without == camera.exposure.gain == camera.config.exposure.max_gain
    score = detect(with_window, PAPER).peak_score / detect(without, PAPER).peak_score
    assert score == pytest.approx(1.0, abs=0.03)


def _sunny_day(physics: TwinPhysics, light_level: float) -> None:
    """Scale the lights of ``physics``'s own model by ``light_level`` (``twin.scenario.room_look``):
    the sun comes out."""
    from twin.scenario.room_look import LookConfig, apply_look
    apply_look(physics.model.ptr, LookConfig(light_level=light_level))


def test_light_above_the_cameras_reach_sets_the_exposure_as_section_v_says():
    """Facing away from the window, the ball 0.8 m ahead. Dimmer than the recorded room (0.6) the camera is at
    its longest exposure and the room renders 0.6 as bright; brighter (1.3 -> 1.4) it shortens the exposure
    as 1.3 / 1.4 = 0.929 and holds the frame's brightness. (From about 1.5 on, MuJoCo clips lit white
    surfaces to pure white, which the camera takes for the window.)"""
    gains, means = {}, {}
    for light_level in (0.6, 1.0, 1.3, 1.4):
        physics = TwinPhysics.from_world(own_model=True)
        _sunny_day(physics, light_level)
        cam = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
        try:
            frame = _look(physics, cam, Pose2D(0, 0, 180), 0.8, frames=3)
        finally:
            cam.close()
        gains[light_level], means[light_level] = cam.exposure.gain, frame.mean()
    max_gain = CameraConfig().exposure.max_gain
    assert gains[0.6] == gains[1.0] == max_gain
    assert means[0.6] / means[1.0] == pytest.approx(0.6, abs=0.03)
    assert gains[1.3] < max_gain
    assert gains[1.4] / gains[1.3] == pytest.approx(1.3 / 1.4, abs=0.01)
    assert means[1.4] == pytest.approx(means[1.3], rel=0.02)


def test_when_the_sun_comes_out_the_exposure_follows_with_a_lag_and_the_ball_with_it():
    """Section V: the ball's pixels fall and rise linearly with the exposure. The room's light goes 1.0 -> 1.4
    between two frames: the first frame after is brighter, then the exposure shortens over about a
    second, and the ball's peak score (Eq. 10, linear in the levels) falls with it."""
    physics = TwinPhysics.from_world(own_model=True)
    cam = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    try:
        before = _look(physics, cam, Pose2D(0, 0, 180), 0.8, frames=3)
        gain_before = cam.exposure.gain
        _sunny_day(physics, 1.4)
        gains, scores = [gain_before], []
        for _ in range(12):
            scores.append(detect(cam.capture(physics.data.ptr, 0.1), PAPER).peak_score)
            gains.append(cam.exposure.gain)
    finally:
        cam.close()
    assert gain_before == cam.config.exposure.max_gain
    assert scores[0] / detect(before, PAPER).peak_score > 1.2  # lit 1.4 x (the felt's emission does not scale)
    assert gains[1] < gain_before
    assert gains[1] - gains[-1] > 0.3 * (gain_before - gains[-1])  # not settled after one frame
    assert abs(gains[-1] - gains[-2]) < 0.01 * gains[-1]          # settled after about a second
    assert gains[-1] < 0.95 * gain_before
    # gains[k] exposed frame k: the ball dims by the exposure's 8.5 % (about 1.5 % of sensor noise on the peak)
    assert scores[-1] / scores[0] == pytest.approx(gains[-2] / gains[0], abs=0.03)


@pytest.mark.parametrize("axis, value, message", [
    ("exposure.max_gain", -1.0, "exposure.min_gain, exposure.max_gain: need 0 < min_gain <= max_gain"),
    ("exposure.min_gain", 2.0, "exposure.min_gain, exposure.max_gain: need 0 < min_gain <= max_gain"),
    ("exposure.target_mean", 300.0, "exposure.target_mean: must be in (0, 255), got 300.0"),
    ("exposure.timeconst_s", float("nan"), "exposure.timeconst_s: must be > 0, got nan"),
    ("exposure.window_radiance", 0.5, "exposure.window_radiance: must be >= 1, got 0.5"),
])
def test_bad_exposure_values_are_named(axis, value, message):
    from twin.sweep.run_axes import run_config
    with pytest.raises(ValueError, match=re.escape(message)):
        run_config({"scenario": "straight", axis: value})


def test_no_gl_backend_names_the_packages():
    code = ("import os; os.environ['MUJOCO_GL'] = 'disable'\n"
            "import twin\nfrom twin.sim.onboard_camera import make_renderer\nfrom twin.sim.physics import TwinPhysics\n"
            "from twin.sim.gl import NoGLBackend\n"
            "try:\n    make_renderer(TwinPhysics.from_world().model.ptr, 60, 80)\n"
            "except NoGLBackend as err:\n    print(err)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert "apt-get install libegl1" in out.stdout and "libosmesa6" in out.stdout, out.stderr


def test_import_twin_does_nothing_and_mujoco_gl_set_means_no_probe():
    code = ("import os, sys, subprocess\n"
            "import twin\n"
            "print('mujoco' in sys.modules, os.environ.get('MUJOCO_GL'))\n"
            "from twin.sim import gl\n"
            "def no_child(*args, **kwargs): raise AssertionError('a probe child')\n"
            "subprocess.run = no_child\n"
            "os.environ['MUJOCO_GL'] = 'osmesa'\n"
            "print(gl.choose_backend())\n")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ["False", "None", "osmesa"], out.stderr


def test_the_twin_command_chooses_the_gl_backend_before_mujoco_loads(tmp_path):
    """With MUJOCO_GL unset MuJoCo alone would bind GLFW, which cannot render headless."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-m", "cli", "run", "straight", "--quiet", "--duration", "0.5",
                          "--out", str(tmp_path)], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "telemetry.csv").is_file()


def test_a_logged_clock_gives_the_logged_times_then_none():
    from twin.sim.onboard_camera import LoggedClock
    clock = LoggedClock([0.12, 0.19, 0.29])
    assert [clock.next_s() for _ in range(4)] == [0.12, 0.19, 0.29, math.inf]
    for bad in ([], [0.1, 0.1], [-0.1, 0.2], [0.1, float("nan")]):
        with pytest.raises(ValueError, match="frame times"):
            LoggedClock(bad)


def test_renderers_of_a_model_no_later_run_shares_are_closed_not_pooled():
    """A look's own model (``own_model``) dies with its run: its renderer must not wait in the pool, where
    no later camera can take it, holding a GL context and the model."""
    from twin.run import RunConfig, run
    from twin.scenario.catalog import get_scenario
    from twin.scenario.room_look import LookConfig
    from twin.sim import onboard_camera as camera_module

    own = TwinPhysics.from_world(own_model=True)
    cam = OnboardCamera(own.model.ptr, CameraConfig(), np.random.default_rng(0))
    renderer = cam._renderer
    cam.close()
    assert all(entry[0] is not own.model.ptr for entry in camera_module._idle_renderers)
    assert renderer._gl_context is None  # closed, its GL context freed
    run(RunConfig(get_scenario("straight"), duration_s=0.3, look=LookConfig(light_level=0.5)))
    assert all(is_shared_model(entry[0]) for entry in camera_module._idle_renderers)


def test_idle_renderers_of_a_world_dropped_from_the_cache_are_closed(monkeypatch):
    from twin.sim import onboard_camera as camera_module
    from twin.sim import physics as physics_module

    confusers = TwinPhysics.from_world(WorldOptions(confusers=True))
    cam = OnboardCamera(confusers.model.ptr, CameraConfig(), np.random.default_rng(0))
    renderer = cam._renderer
    cam.close()
    assert any(entry[3] is renderer for entry in camera_module._idle_renderers)  # pooled while cached
    monkeypatch.setattr(physics_module, "WORLD_CACHE_SIZE", 1)
    penlight = TwinPhysics.from_world(WorldOptions(penlight=True))  # drops every other world
    assert not is_shared_model(confusers.model.ptr)
    OnboardCamera(penlight.model.ptr, CameraConfig(), np.random.default_rng(0)).close()
    assert all(entry[3] is not renderer for entry in camera_module._idle_renderers)
    assert renderer._gl_context is None


def test_frames_delivered_in_pairs_are_captured_earlier_than_logged():
    """Logged 0.08 / 0.12 s apart (the 2019 car): each frame after a short interval is the second of a pair and
    was captured the pair lag earlier; the others at their log times; no lag gives the log times back."""
    from twin.sim.onboard_camera import paired_capture_times
    logged = np.round(np.cumsum(np.r_[0.1, np.tile([0.08, 0.12], 4)]), 3)
    capture = paired_capture_times(logged, 0.05)
    assert capture[1::2] == pytest.approx(logged[1::2] - 0.05) and np.array_equal(capture[::2], logged[::2])
    assert np.diff(capture)[::2] == pytest.approx(np.full(4, 0.03))  # the pair's frames 0.03 s apart
    assert np.array_equal(paired_capture_times(logged, 0.0), logged)
    uneven = paired_capture_times([0.0, 0.1, 0.13, 0.15, 0.3], 0.09)  # two short intervals: one pair, then a frame
    assert uneven == pytest.approx([0.0, 0.1, 0.1, 0.15, 0.3])  # never before the previous capture
    for bad in ([0.2, 0.1, 0.3], [0.0, math.nan, 0.2]):
        with pytest.raises(ValueError, match="frame times"):
            paired_capture_times(bad, 0.05)
    with pytest.raises(ValueError, match="pair_lag_s"):
        CameraConfig(pair_lag_s=0.2)
