"""twin/scenario/room_look.py: the room's light and the ball's colour,
written into the compiled model and seen by the camera."""
import colorsys

import mujoco
import numpy as np
import pytest

from twin.scenario.catalog import get_scenario
from twin.scenario.room_look import LookConfig, apply_look
from twin.sim.onboard_camera import CameraConfig, OnboardCamera
from twin.sim.physics import TwinPhysics


@pytest.fixture()
def physics():
    physics = TwinPhysics.from_world(own_model=True)  # apply_look changes it
    circle = get_scenario("circle")
    physics.place_follower(circle.follower_start)
    physics.place_leader(circle.leader_start)
    physics.sync_kinematics()
    return physics


def _ball(model):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, "truck/ball_yellow")


def test_light_level_and_tint_scale_the_lights_by_hand_worked_factors(physics):
    model = physics.model.ptr
    light = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "ceiling")
    before, head = model.light_diffuse[light].copy(), np.array(model.vis.headlight.ambient)
    apply_look(model, LookConfig(light_level=0.5, light_red_gain=1.2, light_blue_gain=0.8))
    assert model.light_diffuse[light] == pytest.approx(before * [0.6, 0.5, 0.4])  # 0.30 0.30 0.28 in room.xml
    assert np.array(model.vis.headlight.ambient) == pytest.approx(head * [0.6, 0.5, 0.4])


def test_ball_hue_turns_and_brightness_scales_its_value(physics):
    model = physics.model.ptr
    rgba = model.mat_rgba[_ball(model)].copy()
    apply_look(model, LookConfig(ball_hue_shift_deg=360.0))
    assert model.mat_rgba[_ball(model)] == pytest.approx(rgba, abs=1e-6)
    apply_look(model, LookConfig(ball_hue_shift_deg=30.0, ball_brightness=0.5))
    h0, s0, v0 = colorsys.rgb_to_hsv(*rgba[:3])
    h1, s1, v1 = colorsys.rgb_to_hsv(*model.mat_rgba[_ball(model), :3])
    assert ((h1 - h0) % 1.0 == pytest.approx(30 / 360, abs=1e-5) and v1 == pytest.approx(v0 / 2)
            and s1 == pytest.approx(s0))


def test_half_the_light_renders_the_room_half_as_bright_before_the_exposure(physics):
    camera = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    try:
        bright = np.median(camera.radiance(physics.data.ptr))
        apply_look(physics.model.ptr, LookConfig(light_level=0.5))
        dim = np.median(camera.radiance(physics.data.ptr))
    finally:
        camera.close()
    assert dim == pytest.approx(bright / 2, abs=1.0)  # the walls and floor: lit, not emissive


def test_bad_look_values_are_named():
    with pytest.raises(ValueError, match="scene.light_level: must be >= 0"):
        LookConfig(light_level=-1.0)
    with pytest.raises(ValueError, match="scene.ball_brightness: expected a finite number"):
        LookConfig(ball_brightness=float("nan"))


def test_a_run_with_a_look_leaves_the_cached_world_as_built(tmp_path):
    from twin.run import RunConfig, run
    plain = RunConfig(get_scenario("straight"), duration_s=1.0)
    before = run(plain).columns["peak_score"]
    run(RunConfig(get_scenario("straight"), duration_s=1.0, look=LookConfig(light_level=0.3, ball_hue_shift_deg=40)))
    after = run(plain).columns["peak_score"]
    assert after.tolist() == before.tolist()
