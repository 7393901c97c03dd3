"""Frames delivered in pairs (``CameraConfig.pair_lag_s``) in the closed loop: the second frame of a pair is
rendered at its capture time, the controller keeps the delivery (logged) time, and no lag changes nothing."""
from __future__ import annotations

import math

import numpy as np
import pytest

from twin.run import ClosedLoop, RunConfig, run
from twin.scenario.catalog import get_scenario
from twin.sim.camera_config import CameraConfig
from twin.sim.onboard_camera import FrameClock, LoggedClock, paired_capture_times

LOGGED_S = (0.1, 0.2, 0.28, 0.4, 0.48, 0.6)
"""Logged 0.08 / 0.12 s apart after the first two, as the 2019 car's: frames 2 and 4 are the seconds of pairs."""
LAG_S = 0.05
POSE = ("follower_x_m", "follower_y_m", "follower_yaw_deg", "true_range_m", "true_angle_deg")


def _run(frame_times_s, lag_s: float, save_frames: bool = True):
    config = RunConfig(get_scenario("left-turn"), camera=CameraConfig(pair_lag_s=lag_s), duration_s=frame_times_s[-1],
                       frame_times_s=tuple(frame_times_s), save_frames=save_frames)
    return run(config)


def test_the_second_of_a_pair_is_rendered_at_its_capture_time_and_handed_over_at_its_logged_time():
    """Known truth: a run captured at the paired capture times (no lag) renders the same frames, byte for byte,
    up to the first second of a pair, and its truth there is the paired run's; the paired run's controller
    clock (t_s, its dt) is the log's all along."""
    capture = paired_capture_times(LOGGED_S, LAG_S)
    assert capture[2] == pytest.approx(0.23) and capture[4] == pytest.approx(0.43)
    paired = _run(LOGGED_S, LAG_S)
    at_capture = _run(capture[:3], 0.0)
    assert np.array_equal(paired.frames[:3], at_capture.frames)
    for name in POSE:
        assert paired.columns[name][:3] == pytest.approx(at_capture.columns[name], abs=1e-9), name
    assert paired.columns["t_s"] == pytest.approx(LOGGED_S, abs=1e-9)
    assert paired.columns["capture_t_s"] == pytest.approx(capture, abs=1e-9)
    assert np.diff(paired.columns["t_s"]) == pytest.approx(np.diff(LOGGED_S), abs=1e-9)  # the Kalman's dt
    assert at_capture.columns["t_s"][2] == pytest.approx(0.23, abs=1e-9)
    unpaired = _run(LOGGED_S[:3], 0.0)  # rendered at the log time instead: the car has moved on
    assert not np.array_equal(unpaired.frames[2], paired.frames[2])
    assert abs(unpaired.columns["follower_x_m"][2] - paired.columns["follower_x_m"][2]) > 1e-3


def test_without_pairs_or_without_lag_the_run_is_todays():
    """Even intervals have no second of a pair: the lag changes no byte; a lag of 0 is the clock's old times."""
    even = (0.1, 0.2, 0.3, 0.4)
    with_lag, without = _run(even, LAG_S, save_frames=False), _run(even, 0.0, save_frames=False)
    for name, column in without.columns.items():
        assert np.array_equal(with_lag.columns[name], column), name
    assert "capture_t_s" not in without.columns
    assert np.array_equal(with_lag.columns["capture_t_s"], without.columns["t_s"])
    clock = LoggedClock(LOGGED_S, 0.0)
    assert [clock.next_s() for _ in LOGGED_S] == list(LOGGED_S) and clock.delivered_s == LOGGED_S[-1]
    plain, lagless = (FrameClock(10.0, 0.02, np.random.default_rng(3)) for _ in range(2))
    lagged = FrameClock(10.0, 0.02, np.random.default_rng(3), pair_lag_s=0.04)
    for i in range(6):
        t_s, t_lag_s = plain.next_s(), lagged.next_s()
        assert lagless.next_s() == t_s == plain.delivered_s == lagged.delivered_s  # the same deliveries
        assert t_lag_s == (pytest.approx(t_s - 0.04) if i % 2 else t_s)  # every second frame captured earlier


def test_the_command_leaves_at_the_delivery_and_the_truth_is_the_captures():
    """After ``capture`` the physics stands at the delivery time, where the duties are set; the row's truth
    (the follower's pose) is the one at the capture."""
    config = RunConfig(get_scenario("left-turn"), camera=CameraConfig(pair_lag_s=LAG_S), duration_s=0.3,
                       frame_times_s=(0.1, 0.2, 0.28))
    loop = ClosedLoop(config)
    try:
        for expected_capture_s in (0.1, 0.2, 0.23):
            t_capture_s = loop.next_capture_s()
            assert t_capture_s == pytest.approx(expected_capture_s)
            loop.capture(t_capture_s, loop.delivered_s)
            pose_at_capture = None if t_capture_s == loop.delivered_s else loop._captured_truth["follower_x_m"]
            assert loop.t_s == pytest.approx(loop.delivered_s, abs=1e-9)
            truth = loop.act(loop.t_s, 1.0, 1.0)
        assert pose_at_capture is not None and truth["follower_x_m"] == pose_at_capture
        assert abs(loop.physics.follower_pose().x_m - pose_at_capture) > 1e-3  # the car moved on to the delivery
        assert loop.next_capture_s() == math.inf
    finally:
        loop.close()


@pytest.mark.parametrize("bad", [-0.01, math.nan, math.inf, "0.05", True])
def test_a_bad_pair_lag_is_one_line(bad):
    for make in (lambda: LoggedClock(LOGGED_S, bad), lambda: FrameClock(10.0, 0.02, np.random.default_rng(0), bad),
                 lambda: paired_capture_times(LOGGED_S, bad)):
        with pytest.raises(ValueError, match="pair_lag_s") as err:
            make()
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="pair_lag_s"):
        CameraConfig(pair_lag_s=0.1)  # a whole frame interval at 10 Hz


def test_the_open_loop_drive_takes_its_poses_at_the_capture_times():
    """``drive_logged_duties`` with a lag: its capture times are the paired ones, and a capture at its
    predecessor's time is keyed a tie later where times must increase (a leader path's rows)."""
    from calibration.runs.replay_duties import TIE_S, drive_logged_duties, increasing_times_s

    logged = np.array([0.0, 0.1, 0.14, 0.3])  # 0.04 s < the lag: the second frame at its predecessor's time
    drive = drive_logged_duties(logged, np.full(4, 0.6), np.full(4, 0.6), camera=CameraConfig(pair_lag_s=LAG_S),
                                render=False)
    assert drive.capture_s == pytest.approx([0.0, 0.1, 0.1, 0.3])
    assert increasing_times_s(drive.capture_s) == pytest.approx([0.0, 0.1, 0.1 + TIE_S, 0.3], abs=1e-9)
    assert np.all(np.diff(increasing_times_s(drive.capture_s)) > 0)
