"""models/arena, models/leader and the camera together: frames whose ball reads its true range and
colour wherever the cars stand, in a textured room (the recorded frames' numbers: README)."""

import mujoco
import numpy as np
import pytest

from calibration.runs.domain_gap import frame_stats
from controller.params import preset
from controller.perception import detect
from twin.scenario.catalog import SCENARIOS
from twin.sim.onboard_camera import CameraConfig, OnboardCamera
from twin.sim.physics import Pose2D, TwinPhysics

PAPER = preset("paper")
POSES = [Pose2D(x, y, heading) for x, y in ((0.0, 0.0), (-1.5, 1.0), (1.0, 1.0)) for heading in (0, 90, 180, 270)]
"""Twelve places and headings about the room: towards the window, away from it, across it."""
RANGES_M = (0.5, 0.65, 0.9)


@pytest.fixture(scope="module")
def physics() -> TwinPhysics:
    return TwinPhysics.from_world()


@pytest.fixture(scope="module")
def renders(physics):
    """(pose index, true range m, frame) with the ball straight ahead at each range, seen from each pose."""
    camera = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    out = []
    try:
        for i, pose in enumerate(POSES):
            for range_m in RANGES_M:
                physics.reset()
                physics.place_follower(pose)
                physics.place_ball(range_m, 0.0)
                camera.reset()  # the exposure settles on the scene, as on a car standing still
                frame = camera.capture(physics.data.ptr, dt_s=0.1)
                out.append((i, physics.true_range_angle()[0], frame))
    finally:
        camera.close()
    return out


def test_the_raw_range_reads_the_truth_wherever_the_cars_stand(renders):
    """Eq. 14 with the report's 0.59 on the mask of Eq. 11 (0.8 x peak): the lit share of the ball
    must not depend on where the cars are (with the old ceiling lamp and window beam: 0.77-1.44)."""
    ratios = np.full((len(POSES), len(RANGES_M)), np.nan)
    for k, (i, true_range_m, frame) in enumerate(renders):
        found = detect(frame, PAPER)
        assert found.visible
        ratios[i, k % len(RANGES_M)] = found.range_m / true_range_m
    per_pose = np.median(ratios, axis=1)
    assert np.all((per_pose >= 0.9) & (per_pose <= 1.15)), per_pose.round(2)
    assert 0.95 <= np.median(ratios) <= 1.07


def test_the_ball_has_the_recorded_colour(renders):
    """The real ball's mask: median RGB (120-150, 145-175, 11-16)."""
    rgb = np.median([np.median(f[detect(f, PAPER, with_mask=True).mask], axis=0) for _, _, f in renders], axis=0)
    assert 120 <= rgb[0] <= 150 and 145 <= rgb[1] <= 175 and 11 <= rgb[2] <= 16, rgb


REAL_BALL_GREEN_SLOPE = 0.120
"""leftTurnKalman's ball green against its frame mean (``test_the_real_cameras_exposure_stayed_put``)."""
SLOPE_TOLERANCE = 0.2
"""Levels per level: 15 levels (10 %) of ball green over the real run's frame means 50-128; an exposure
holding the frame mean would give about -152 / 90 = -1.7."""


def test_the_real_cameras_exposure_stayed_put_as_the_window_came_and_went(real_runs):
    """leftTurnKalman, the car's own mask (>= 20 px: 67 frames): the frame mean runs from 50 to 128 as the
    window comes into view and goes, while the ball's median green keeps 152 (slope +0.12 levels per level,
    95 % bootstrap interval 0.07-0.18; its 5th to 95th percentile within 13 %)."""
    from controller.runlog import load_run

    run = load_run(real_runs / "leftTurnKalman")
    frames, masks = np.asarray(run.camera), np.asarray(run.mask)
    keep = masks.sum(axis=(1, 2)) >= 20
    means = frames[keep].reshape(int(keep.sum()), -1).mean(axis=1)
    greens = np.array([np.median(f[m][:, 1]) for f, m in zip(frames[keep], masks[keep])])
    assert len(means) == 67 and means.min() < 51 and means.max() > 128
    assert np.polyfit(means, greens, 1)[0] == pytest.approx(REAL_BALL_GREEN_SLOPE, abs=0.001)
    assert np.median(greens) == 152.5 and np.percentile(greens, 95) / np.percentile(greens, 5) < 1.14


def test_the_twins_ball_keeps_its_brightness_as_the_frame_mean_swings(renders):
    """The 36 views of ``renders`` (frame means 88-124, the window in six): the twin's slope within
    ``SLOPE_TOLERANCE`` of the real run's (the exposure that held the metered light without a ceiling: -0.60)."""
    frames = np.stack([frame for _, _, frame in renders])
    stats = frame_stats("twin", frames, np.arange(len(frames)) * 0.1, np.array([r for _, r, _ in renders]))
    assert stats.ball_green_slope == pytest.approx(REAL_BALL_GREEN_SLOPE, abs=SLOPE_TOLERANCE)
    assert np.ptp(frames.mean(axis=(1, 2, 3))) > 30  # the scenes differ; the exposure does not undo it


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_the_ball_has_the_recorded_colour_in_every_scenario(scenario, tmp_path):
    """The first 3 s of each scenario's closed loop (the window in view in most): the ball's median RGB in
    the real (120-150, 145-175, 11-16), the frame mean within the real runs' 50-126 (5th-95th percentile)."""
    from calibration.runs.domain_gap import run_stats
    from twin.run import RunConfig, run
    from twin.scenario.catalog import get_scenario

    run(RunConfig(get_scenario(scenario), PAPER, seed=0, duration_s=3.0, save_frames=True), tmp_path)
    stats = run_stats(tmp_path)
    r, g, b = stats.ball_rgb
    assert 120 <= r <= 150 and 145 <= g <= 175 and 11 <= b <= 16, stats.ball_rgb
    assert 50 <= stats.image_mean <= 126


def test_the_room_lights_that_shade_point_straight_down(physics):
    """Only light from straight down (and fill) shades a ball alike from every side."""
    model = physics.model.ptr
    for light in range(model.nlight):
        if model.light_bodyid[light] == 0 and model.light_diffuse[light].max() > 0:  # the room's, not the penlight
            assert model.light_type[light] == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, model.light(light).name
            assert model.light_dir[light] == pytest.approx([0, 0, -1]), model.light(light).name


@pytest.mark.parametrize("geom", ["floor", "sofa_seat", "armchair", "table", "shelf", "picture_north",
                                  "picture_south", "door"])
def test_the_room_is_textured(physics, geom):
    model = physics.model.ptr
    material = model.geom_matid[model.geom(geom).id]
    assert material >= 0 and model.mat_texid[material, mujoco.mjtTextureRole.mjTEXROLE_RGB] >= 0


def test_the_textured_room_gives_the_odometry_edges(physics):
    """36 views about the room without the truck: the median RMS of the horizontal gradient above the
    horizon is about 15 levels (the untextured room: 6.3; a blank wall with the sensor's noise: 3.3)."""
    camera = OnboardCamera(physics.model.ptr, CameraConfig(), np.random.default_rng(0))
    rms = []
    try:
        for x, y in ((0.0, 0.0), (-1.5, 1.0), (1.0, 1.0)):
            for heading in range(0, 360, 30):
                physics.reset()
                physics.place_follower(Pose2D(x, y, heading))
                physics.place_leader(Pose2D(5.0, 5.0, 0.0))  # out of the room
                physics.sync_kinematics()
                camera.reset()
                gray = camera.capture(physics.data.ptr, dt_s=0.1).astype(float).mean(axis=2)
                rms.append(np.sqrt(np.mean(np.diff(gray[:40], axis=1) ** 2)))
    finally:
        camera.close()
    assert np.median(rms) > 10.0
