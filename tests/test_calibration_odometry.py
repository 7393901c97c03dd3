"""calibration/runs/odometry.py: yaw rate from onboard frames, against known rotations."""
import math

import cv2
import numpy as np
import pytest

from calibration.runs.odometry import CameraGeometry, OdometryConfig, estimate_yaw
from calibration.runs.replay_duties import drive_logged_duties
from cli.drive import DRIVE_STARTS
from controller.params import PerceptionParams
from twin.sim.camera_config import CameraConfig
from twin.sim.fixed_duty_motion import ORIGIN

GEOMETRY = CameraGeometry.from_perception(PerceptionParams())


def _panorama(seed: int = 0, width: int = 1440, height: int = 120) -> np.ndarray:
    """A textured 360 deg strip (4 columns per degree): smoothed noise, as a room's clutter."""
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, (height, width)).astype(np.float32)
    noise = cv2.GaussianBlur(noise, (0, 0), 3.0)
    noise = (noise - noise.min()) / (noise.max() - noise.min()) * 200 + 20
    return noise


def _pinhole_view(panorama: np.ndarray, heading_deg: float) -> np.ndarray:
    """What the 80x60 pinhole of Eq. 13 sees of the strip when the car heads ``heading_deg`` (counter-clockwise)."""
    g = GEOMETRY
    u = np.arange(g.width_px) + 0.5
    v = np.arange(g.height_px) - (g.height_px - 1) / 2.0
    azimuth_deg = np.degrees(np.arctan((u - g.centre_x_px) / g.focal_px))  # clockwise, to the right
    elevation = v[:, None] * np.cos(np.radians(azimuth_deg))[None, :] / g.focal_px  # tan, over the cylinder
    columns = ((azimuth_deg - heading_deg) * 4.0) % panorama.shape[1]
    rows = panorama.shape[0] / 2.0 + elevation * 100.0
    grey = cv2.remap(panorama, np.broadcast_to(columns, rows.shape).astype(np.float32), rows.astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return np.repeat(np.clip(grey + 0.5, 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)


def test_geometry_spans_eq13():
    left, right = GEOMETRY.azimuth_span_rad
    assert math.degrees(left) == pytest.approx(-29.2)
    assert math.degrees(right) == pytest.approx(-29.2 + 49.5)
    assert GEOMETRY.focal_px == pytest.approx(86.13, abs=0.05)  # the twin camera's (models/follower)
    assert GEOMETRY.deg_per_column == pytest.approx(49.5 / 80)


@pytest.mark.parametrize("rate_dps", [-120.0, 0.0, 45.0, 130.0])
def test_known_rotation_of_a_textured_scene(rate_dps):
    """A pure rotation at a known rate, 10 Hz: the rate comes back within 2 % (or 0.5 deg/s)."""
    panorama = _panorama()
    t_s = 0.1 * np.arange(16)
    frames = np.stack([_pinhole_view(panorama, rate_dps * t) for t in t_s])
    track = estimate_yaw(frames, t_s)
    assert np.all(np.isfinite(track.yaw_rate_dps))
    assert np.all(track.pair_consistent[1:]) and np.min(track.pair_ncc[1:]) > 0.9
    assert np.median(track.yaw_rate_dps) == pytest.approx(rate_dps, rel=0.02, abs=0.5)
    assert np.diff(track.yaw_deg) == pytest.approx(np.full(15, rate_dps * 0.1), abs=0.3)


def test_frames_captured_in_pairs_logged_evenly():
    """The 2019 car's timing: captures alternately 0.025 and 0.175 s apart, logged 0.1 s apart. Single
    pairs read 25 and 175 % of the rate; the even window of four intervals reads it within 2 %."""
    panorama = _panorama(1)
    rate_dps = 50.0
    capture_s = np.cumsum(np.r_[0.0, np.tile([0.025, 0.175], 8)])
    logged_s = 0.1 * np.arange(len(capture_s))
    frames = np.stack([_pinhole_view(panorama, rate_dps * t) for t in capture_s])
    track = estimate_yaw(frames, logged_s)
    single = track.pair_yaw_deg[1:] / 0.1
    assert single[0] == pytest.approx(12.5, rel=0.05) and single[1] == pytest.approx(87.5, rel=0.05)
    inner = track.yaw_rate_dps[2:-2]
    assert inner == pytest.approx(np.full(len(inner), rate_dps), rel=0.02)


def test_blank_frames_give_no_rate():
    """Nothing to match (a flat wall with sensor noise): no confident pair, so no number."""
    rng = np.random.default_rng(0)
    frames = np.clip(120 + 1.5 * rng.standard_normal((6, 60, 80, 3)), 0, 255).astype(np.uint8)
    track = estimate_yaw(frames, 0.1 * np.arange(6))
    assert np.all(np.isnan(track.yaw_rate_dps)) and np.all(track.segment == -1)
    assert not track.pair_consistent.any()


@pytest.mark.parametrize("duties, rate_hz, start", [((0.0, 1.0), 10.0, ORIGIN), ((0.26, 1.0), 5.0, ORIGIN),
                                                   ((1.0, 1.0), 15.0, DRIVE_STARTS[0])])
def test_twin_renders_at_known_yaw_rate(duties, rate_hz, start):
    """The twin's camera while the follower spins (or drives straight, towards the furnished east end):
    the median error of the rate against the physics' heading over the same frames is within 10 % or 5 deg/s."""
    n = 12
    t_s = np.r_[0.0, 1.2 + np.arange(n) / rate_hz]  # the command at 0, frames once the spin is steady
    drive = drive_logged_duties(t_s, np.full(n + 1, duties[0]), np.full(n + 1, duties[1]),
                                camera=CameraConfig(jitter_s=0.0), start=start, seed=1)
    track = estimate_yaw(drive.frames[1:], t_s[1:])
    ok = track.rate_from >= 0
    assert ok.sum() >= n // 2
    true = (drive.yaw_deg[1:][track.rate_to[ok]] - drive.yaw_deg[1:][track.rate_from[ok]]) / (
        t_s[1:][track.rate_to[ok]] - t_s[1:][track.rate_from[ok]])
    error = np.median(np.abs(track.yaw_rate_dps[ok] - true))
    assert error <= max(0.1 * abs(np.median(true)), 5.0)
    assert not drive.bumped.any()


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="uint8"):
        estimate_yaw(np.zeros((3, 60, 80)), [0.0, 0.1, 0.2])
    with pytest.raises(ValueError, match="3 frames"):
        estimate_yaw(np.zeros((3, 60, 80, 3), np.uint8), [0.0, 0.1])
    with pytest.raises(ValueError, match="finite"):
        estimate_yaw(np.zeros((2, 60, 80, 3), np.uint8), [0.0, math.nan])
    with pytest.raises(ValueError, match="window_frames"):
        OdometryConfig(window_frames=3)


def test_a_weak_match_is_kept_only_where_a_triangle_of_frames_vouches_for_it():
    """NCC between min_weak_ncc and min_ncc: kept when the three pairs of a triangle close within outlier_deg."""
    from calibration.runs.odometry import PairMatch, kept_matches
    config = OdometryConfig()
    matches = [PairMatch(0, 1, 1.0, 0.9, 0), PairMatch(1, 2, 9.0, 0.55, 0), PairMatch(0, 2, 10.3, 0.5, 0),
               PairMatch(2, 3, 8.0, 0.6, 0), PairMatch(1, 3, 30.0, 0.6, 0),  # 9 + 8 is not 30: no triangle
               PairMatch(3, 4, 1.0, 0.4, 0)]  # below min_weak_ncc
    kept = {(m.first, m.second) for m in kept_matches(matches, config)}
    assert kept == {(0, 1), (1, 2), (0, 2)}


def test_the_2019_pivot_entered_at_speed_reads_its_rate_not_a_pairs_small_shift(real_runs):
    """leftTurnKalman frames 20-32 (the first pivot, 0.26 / 1.0, entered at full speed): the matches across a
    pair of frames score 0.45-0.7; kept through their triangles, every rate reads 40-70 deg/s where the
    confident pairs alone gave two-frame segments reading 12-19 (a pair's 1 deg shift over 0.08 s)."""
    with np.load(real_runs / "leftTurnKalman" / "frames.npz") as npz:
        frames = npz["camera"][16:36]
    import csv
    with open(real_runs / "leftTurnKalman" / "telemetry.csv", newline="") as f:
        t_s = np.array([float(row["time_s"]) for row in csv.DictReader(f)])[16:36]
    rates = estimate_yaw(frames, t_s).yaw_rate_dps[20 - 16:31 - 16]
    assert np.all((rates > 40.0) & (rates < 70.0)), rates
    strict = estimate_yaw(frames, t_s, config=OdometryConfig(min_weak_ncc=0.7)).yaw_rate_dps[24 - 16:33 - 16]
    assert np.nanmax(strict) < 25.0
