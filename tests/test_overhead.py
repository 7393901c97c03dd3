"""calibration/overhead/tracks.py: the floor camera's round trip, the ball-based fit,
the circle fit, the motion start."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from calibration.overhead import tracks as ov

CAMERA = ov.FloorCamera(focal_px=1100.0, height_m=0.32, pitch_deg=6.0)

OVERHEAD_DATA = Path(__file__).resolve().parents[1] / "data" / "overhead"


def _floor_grid() -> np.ndarray:
    x, y = np.meshgrid(np.linspace(-1.5, 1.5, 7), np.linspace(0.8, 6.0, 9))
    return np.column_stack([x.ravel(), y.ravel()])


@pytest.mark.parametrize("z_m", [0.0, ov.BALL_CENTER_HEIGHT_M])
def test_floor_points_round_trip_within_a_millimetre(z_m):
    floor = _floor_grid()
    pixels = CAMERA.project(np.column_stack([floor, np.full(len(floor), z_m)]))
    assert np.all((pixels[:, 1] > CAMERA.horizon_v_px()))  # every floor point is below the horizon
    back = CAMERA.to_floor(pixels, z_m)
    assert np.max(np.abs(back - floor)) < 1e-3


def test_projection_matches_hand_worked_numbers():
    level = ov.FloorCamera(focal_px=1000.0, height_m=0.5, pitch_deg=0.0)
    # a floor point 4 m ahead and 1 m right: 1000 * 1 / 4 = 250 px right of centre, 1000 * 0.5 / 4 = 125 px below
    assert level.project([[1.0, 4.0, 0.0]])[0] == pytest.approx([640 + 250, 360 + 125])
    # pitched down 10 deg, the horizon is 1000 tan(10 deg) = 176.3 px above the centre
    assert ov.FloorCamera(1000.0, 0.5, 10.0).horizon_v_px() == pytest.approx(360 - 176.327, abs=1e-3)


def test_pixels_above_the_horizon_have_no_floor_point():
    assert np.all(np.isnan(CAMERA.to_floor([[640, CAMERA.horizon_v_px() - 5]], 0.0)))


def _ball_sightings(camera: ov.FloorCamera, floor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centres = np.column_stack([floor, np.full(len(floor), ov.BALL_CENTER_HEIGHT_M)])
    pixels = camera.project(centres)
    range_m = camera.range_m(floor, ov.BALL_CENTER_HEIGHT_M)
    diameter = 2 * camera.focal_px * np.tan(np.arcsin(ov.BALL_DIAMETER_M / 2 / range_m))
    return pixels, diameter


def test_ball_sizes_recover_height_and_pitch():
    pixels, diameter = _ball_sightings(CAMERA, _floor_grid())
    fit = ov.fit_height_pitch(pixels, diameter, CAMERA.focal_px)
    assert fit.camera.height_m == pytest.approx(CAMERA.height_m, abs=1e-4)
    assert fit.camera.pitch_deg == pytest.approx(CAMERA.pitch_deg, abs=1e-3)


def _circle_track(rate_dps: float, noise_m: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(0, 12, 1 / 30)
    angle = math.radians(rate_dps) * t + 0.3
    x = 0.2 + 1.1 * np.cos(angle) + rng.normal(0, noise_m, t.size)
    y = 3.0 + 1.1 * np.sin(angle) + rng.normal(0, noise_m, t.size)
    return t, x, y


@pytest.mark.parametrize("rate_dps, direction", [(25.0, "counter-clockwise"), (-40.0, "clockwise")])
def test_circle_fit_radius_speed_and_sense(rate_dps, direction):
    t, x, y = _circle_track(rate_dps, noise_m=0.01)
    fit = ov.fit_circle(t, x, y)
    assert fit.radius_m == pytest.approx(1.1, abs=0.005)
    assert (fit.center_x_m, fit.center_y_m) == pytest.approx((0.2, 3.0), abs=0.005)
    assert fit.speed_mps == pytest.approx(1.1 * math.radians(abs(rate_dps)), rel=0.01)
    assert fit.direction == direction
    assert fit.rms_m == pytest.approx(0.01, rel=0.2)


def test_focal_length_from_a_round_circle():
    """Sightings of a ball driven round a circle, through a camera of known focal length: the fit finds it."""
    t, x, y = _circle_track(30.0)
    pixels, diameter = _ball_sightings(CAMERA, np.column_stack([x, y]))
    camera_fit, circle = ov.fit_focal_on_circle(t, pixels, diameter)
    assert camera_fit.camera.focal_px == pytest.approx(CAMERA.focal_px, rel=0.01)
    assert circle.radius_m == pytest.approx(1.1, rel=0.01)


def test_start_of_motion():
    t = np.arange(0, 6, 0.05)
    x = np.where(t < 3.0, 0.0, 0.2 * (t - 3.0))  # 0.2 m/s from 3 s: 5 cm after 0.25 s
    x = x + np.where(np.arange(t.size) == 20, 0.2, 0.0)  # one wild sighting at 1 s does not start it
    assert ov.start_of_motion_s(t, x, np.zeros_like(t), still_until_s=2.0) == pytest.approx(3.3, abs=0.051)


def test_bad_calibration_file_is_one_line(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[camera]\nfocal_px = 1000\n", encoding="utf-8")
    with pytest.raises(ValueError, match="run.toml: missing key"):
        ov.load_calibration(path)


def test_align_by_range_finds_a_known_offset():
    t_video = np.arange(0, 20, 1 / 20)
    distance = 0.8 + 0.3 * np.sin(t_video / 1.3) + 0.1 * np.sin(t_video * 2.1)
    tracks = np.full((t_video.size, 7), np.nan)
    tracks[:, 0], tracks[:, 1], tracks[:, 2], tracks[:, 4], tracks[:, 5] = t_video, distance, 0, 0, 0
    log_t = np.arange(0.1, 9, 0.1)
    log_range = np.interp(log_t + 7.3, t_video, distance) - 0.1  # the camera sits 10 cm ahead of the centre
    log_range[30:50] = np.nan  # a blind span
    match = ov.align_by_range(tracks, log_t, log_range, guess_s=7.0)
    assert match.offset_s == pytest.approx(7.3, abs=0.011)
    assert match.bias_m == pytest.approx(0.1, abs=1e-3)
    assert match.rms_m < 2e-3


def test_path_error_undoes_a_rigid_move_and_measures_the_rest():
    t_video = np.arange(0, 10, 0.05)
    follower = np.column_stack([0.1 * t_video, 1.0 + 0.05 * t_video ** 1.5])
    truck = np.column_stack([0.5 * np.cos(t_video / 3), 2.0 + 0.5 * np.sin(t_video / 3)])
    tracks = np.column_stack([t_video, truck, np.ones_like(t_video), follower, np.ones_like(t_video)])
    angle = math.radians(35.0)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    shift = np.array([-1.0, 0.4])
    offset_s = 2.0
    log_t = t_video[40:] - offset_s  # the log covers video 2 s to the end

    def to_log(xy: np.ndarray) -> np.ndarray:
        return (xy - shift) @ rot  # the inverse of p -> rot @ p + shift

    path = to_log(truck[40:]) + np.array([0.03, 0.04])  # a 5 cm error on the truck
    err = ov.path_error(tracks, offset_s, log_t, to_log(follower[40:]), log_t, path)
    assert err.rotation_deg == pytest.approx(35.0, abs=1e-6)
    assert err.anchor_rms_m < 1e-9
    assert err.rms_m == pytest.approx(0.05, abs=1e-6) and err.max_m == pytest.approx(0.05, abs=1e-6)


def test_a_length_across_the_line_of_sight_is_pixels_times_depth_over_focal():
    """Level camera 0.5 m up: a 10 cm segment on the floor 2 m ahead spans 1000 * 0.1 / 2 = 50 px."""
    camera = ov.FloorCamera(focal_px=1000.0, height_m=0.5, pitch_deg=0.0)
    ends = camera.project(np.array([[-0.05, 2.0, 0.0], [0.05, 2.0, 0.0]]))
    assert ends[1, 0] - ends[0, 0] == pytest.approx(50.0)
    label = ov.KnownLength("segment", 0.0, tuple(ends[0]), tuple(ends[1]), 0.0, 0.1)
    assert ov.measured_lengths_m(camera, [label])[0] == pytest.approx(0.1)


def test_height_for_lengths_recovers_the_true_height_from_a_wrong_one():
    truth = ov.FloorCamera(focal_px=1030.0, height_m=0.85, pitch_deg=21.0)
    labels = []
    for x_m, y_m, z_m in [(0.3, 0.9, 0.03), (-0.4, 1.8, 0.03), (0.8, 2.6, 0.1)]:
        ends = truth.project(np.array([[x_m - 0.085, y_m, z_m], [x_m + 0.085, y_m, z_m]]))
        labels.append(ov.KnownLength("width", 0.0, tuple(ends[0]), tuple(ends[1]), z_m, 0.17))
    wrong = ov.FloorCamera(focal_px=1030.0, height_m=0.65, pitch_deg=21.0)
    assert ov.check_scale(wrong, labels).ratio == pytest.approx((0.65 - 0.05) / (0.85 - 0.05), rel=0.05)
    assert ov.height_for_lengths(wrong, labels) == pytest.approx(0.85, abs=1e-6)


@pytest.mark.parametrize("run", ["leftTurnKalman", "sporadicObscurationNoKalman", "30sCircle"])
def test_shipped_calibrations_give_the_follower_its_true_size(run):
    """The independent scale check: hand-labelled tyres and widths (not the ball) come out true within 8 %.

    At the heights the ball's sizes alone gave (0.666, 0.560, 0.770 m) they came out 0.71, 0.82, 0.73.
    """
    calibration = ov.load_calibration(OVERHEAD_DATA / f"{run}.toml")
    check = ov.check_scale(calibration.camera, calibration.lengths)
    assert check.ratio == pytest.approx(1.0, abs=0.08)
    ball_only = dataclasses.replace(calibration.camera, height_m={"leftTurnKalman": 0.6657, "30sCircle": 0.7701,
                                                                  "sporadicObscurationNoKalman": 0.56}[run])
    assert ov.check_scale(ball_only, calibration.lengths).ratio < 0.85


def _load_edited(tmp_path: Path, old: str, new: str) -> ov.RunCalibration:
    """leftTurnKalman's calibration with ``old`` replaced by ``new``."""
    path = tmp_path / "bad.toml"
    text = (OVERHEAD_DATA / "leftTurnKalman.toml").read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new), encoding="utf-8")
    return ov.load_calibration(path)


def test_the_clips_log_offset_is_read_and_a_bad_one_is_one_line(tmp_path):
    assert ov.load_calibration(OVERHEAD_DATA / "leftTurnKalman.toml").log_offset_s == 7.0
    assert ov.load_calibration(OVERHEAD_DATA / "30sCircle.toml").log_offset_s is None  # no onboard log
    for bad in ('"7"', "true", "nan", "1e9"):
        with pytest.raises(ValueError, match="alignment.log_offset_s"):
            _load_edited(tmp_path, "log_offset_s = 7.0", f"log_offset_s = {bad}")


def test_a_broken_length_label_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="out of range"):
        _load_edited(tmp_path, "length_m = 0.17", "length_m = -1")


def test_the_balls_height_over_the_trucks_hubs_is_recovered_and_places_its_track():
    camera = ov.FloorCamera(focal_px=1030.0, height_m=0.92, pitch_deg=21.0)
    hubs, ball = np.array([0.3, 2.2, ov.HUB_HEIGHT_M]), np.array([0.3, 2.2, 0.215])  # the ball straight above them
    hubs_px, ball_px = camera.project(np.array([hubs, ball]))
    assert ov.ball_height_over_hubs_m(camera, ball_px, hubs_px) == pytest.approx(0.215, abs=1e-5)
    pixels = np.array([[0.0, *ball_px, 30.0, 1.0, np.nan, np.nan, 0.0]])
    on_its_plane = ov.floor_tracks(pixels, camera, 0.215)[0, 1:3]
    assert on_its_plane == pytest.approx([0.3, 2.2], abs=1e-6)
    on_the_model = ov.floor_tracks(pixels, camera)[0, 1:3]
    # on the model's 16.5 cm plane the ray runs on past the ball, 0.05 m lower: by 0.05 / (0.92 - 0.215) of its
    # run from the camera's foot
    assert np.hypot(*on_the_model) - np.hypot(0.3, 2.2) == pytest.approx(0.05 / (0.92 - 0.215) * np.hypot(0.3, 2.2),
                                                                         rel=0.01)


@pytest.mark.parametrize("run, height_cm", [("leftTurnKalman", 21.0), ("sporadicObscurationNoKalman", 24.2),
                                            ("30sCircle", 24.9)])
def test_shipped_clips_place_the_ball_over_the_trucks_hubs(run, height_cm):
    """Measured 2026-12-15 in each clip's own camera (the labels' scale): 21-25 cm, not the model's 16.5
    (sporadic's 22.7 became 24.2 at the floorboards' pitch, 2026-12-24)."""
    assert 100 * ov.load_calibration(OVERHEAD_DATA / f"{run}.toml").ball_height_m == pytest.approx(height_cm, abs=0.1)


def test_hub_labels_go_together_and_are_checked_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="go together; missing 'ball_over_hubs_px'"):
        _load_edited(tmp_path, "ball_over_hubs_px = [891, 271]\n", "")
    with pytest.raises(ValueError, match="stands over the hubs at no height"):
        _load_edited(tmp_path, "ball_over_hubs_px = [891, 271]", "ball_over_hubs_px = [891, 700]")


def test_the_turn_against_the_video_counts_whole_revolutions_and_ignores_a_rigid_move():
    """A path that drives straight, circles 1.5 turns and drives straight again, seen by the video rigidly moved
    and turned 20 deg less in its circle: the path turns 540 deg, the video 520; where they agree, 0 cm off."""
    t = np.arange(0.0, 12.0, 0.05)
    def path(total_deg: float) -> tuple[np.ndarray, np.ndarray]:
        heading = np.radians(np.clip((t - 3.0) / 6.0, 0.0, 1.0) * total_deg)
        xy = np.cumsum(0.05 * 0.4 * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)
        return xy, np.degrees(heading)
    xy, heading = path(540.0)
    video_xy, _ = path(520.0)
    angle = math.radians(35.0)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    def video(follower_xy: np.ndarray) -> np.ndarray:
        return np.column_stack([t + 2.0, np.zeros((len(t), 3)), follower_xy @ rot.T + [1.0, -0.5], np.ones_like(t)])
    check = ov.turn_against_video(video(video_xy), 2.0, t, xy, heading)
    assert check.path_turn_deg == pytest.approx(540.0, abs=0.5)
    assert check.video_turn_deg == pytest.approx(520.0, abs=0.5)
    same = ov.turn_against_video(video(xy), 2.0, t, xy, heading)
    assert same.fit.rms_m < 1e-9 and same.video_turn_deg == pytest.approx(540.0, abs=0.5)
