"""twin/scenario/faults.py: each fault does what it says in a closed-loop run, and shows in telemetry and the plot."""
import dataclasses

import numpy as np
import pytest

from twin.run import TRUTH_COLUMNS, RunConfig, run
from twin.scenario.catalog import get_scenario
from twin.scenario.faults import FAULT_COLUMNS, FaultConfig
from twin.sim.camera_config import CameraConfig
from twin.sweep.run_axes import apply_axes
from twin.viz.plots import range_angle_figure

STEADY = CameraConfig(jitter_s=0.0)  # frames every 0.1 s exactly


def _run(duration_s=3.05, **faults):
    config = RunConfig(get_scenario("straight"), camera=STEADY, duration_s=duration_s, faults=FaultConfig(**faults))
    return run(config).columns


@pytest.fixture(scope="module")
def healthy():
    return _run()


def test_a_healthy_run_has_no_fault_columns(healthy):
    assert not set(FAULT_COLUMNS) & set(healthy) and set(TRUTH_COLUMNS) <= set(healthy)
    assert len(healthy["t_s"]) == 30  # 3 s at 10 Hz


def test_a_camera_stall_delivers_no_frame_in_its_span_and_counts_them():
    cols = _run(stall_start_s=1.05, stall_duration_s=0.4)  # loses the frames at 1.1, 1.2, 1.3, 1.4 s
    t = cols["t_s"]
    assert not np.any((t >= 1.05) & (t < 1.45))
    assert len(t) == 26 and cols["fault_dropped_frames"].sum() == 4
    after = np.argmax(t > 1.45)
    assert cols["fault_dropped_frames"][after] == 4 and t[after] == pytest.approx(1.5)


def test_a_scenario_can_carry_its_faults_and_a_run_s_own_take_their_place():
    stalled = dataclasses.replace(get_scenario("straight"),
                                  faults=FaultConfig(stall_start_s=1.05, stall_duration_s=0.4))
    cols = run(RunConfig(stalled, camera=STEADY, duration_s=3.05)).columns
    assert len(cols["t_s"]) == 26 and cols["fault_dropped_frames"].sum() == 4  # as the run option above
    own = run(RunConfig(stalled, camera=STEADY, duration_s=3.05, faults=FaultConfig(stall_start_s=2.05,
                                                                                  stall_duration_s=0.2))).columns
    assert own["fault_dropped_frames"].sum() == 2 and not np.any((own["t_s"] >= 2.05) & (own["t_s"] < 2.25))
    with pytest.raises(ValueError, match="fault"):
        RunConfig(dataclasses.replace(stalled, faults=FaultConfig(stall_start_s=9.0, stall_duration_s=0.2)),
                  duration_s=3.0).run_duration_s


def test_dropped_frames_come_at_their_probability_and_bursts_in_runs():
    cols = _run(duration_s=10.05, drop_probability=0.3)
    dropped = cols["fault_dropped_frames"].sum()
    share = dropped / (dropped + len(cols["t_s"]))
    assert 0.3 - 3 * 0.046 < share < 0.3 + 3 * 0.046  # binomial, 100 frames
    bursts = _run(duration_s=10.05, burst_probability=0.1, burst_frames=3)["fault_dropped_frames"]
    assert bursts.sum() > 0 and all(n % 3 == 0 for n in bursts[:-1])  # whole bursts, back to back at most


def test_a_dead_right_motor_turns_the_car_right(healthy):
    cols = _run(motor_side="right", motor_factor=0.0)
    assert np.all(cols["fault_duty_factor_right"] == 0.0) and np.all(cols["fault_duty_factor_left"] == 1.0)
    turn_deg = cols["follower_yaw_deg"][-1] - cols["follower_yaw_deg"][0]
    healthy_turn = healthy["follower_yaw_deg"][-1] - healthy["follower_yaw_deg"][0]
    assert turn_deg < healthy_turn - 10.0  # clockwise: only the left wheels push


def test_a_draining_battery_loses_its_volts_and_the_car_its_speed(healthy):
    cols = _run(battery_drain_v_per_min=60.0)  # 1 V per second
    emf0 = cols["fault_battery_emf_v"][0] + cols["t_s"][0]
    assert np.allclose(cols["fault_battery_emf_v"], emf0 - cols["t_s"])

    def travelled(c):
        return np.hypot(c["follower_x_m"][-1] - c["follower_x_m"][0], c["follower_y_m"][-1] - c["follower_y_m"][0])
    assert travelled(cols) < travelled(healthy) - 0.05


def test_latency_spikes_delay_the_commands_and_show_in_the_plot():
    cols = _run(latency_spike_probability=0.5, latency_spike_s=0.2)
    late = cols["fault_latency_s"] > STEADY.latency_s + 1e-9
    assert 0.2 < late.mean() < 0.8 and np.allclose(cols["fault_latency_s"][late], STEADY.latency_s + 0.2)
    fig = range_angle_figure(cols, 0.45)
    labels = {t.get_text() for t in fig.legends[0].get_texts()}
    assert {"late command"} <= labels


def test_the_plot_marks_lost_frames_and_a_weak_motor():
    cols = _run(stall_start_s=1.05, stall_duration_s=0.4, motor_factor=0.5, motor_fault_s=2.0)
    labels = {t.get_text() for t in range_angle_figure(cols, 0.45).legends[0].get_texts()}
    assert {"frames lost before", "weak motor / battery"} <= labels


def test_fault_axes_set_through_twin_axes_and_bad_values_are_named():
    config = apply_axes(RunConfig(get_scenario("straight")), {"fault.drop_probability": 0.1})
    assert config.faults == dataclasses.replace(FaultConfig(), drop_probability=0.1)
    for bad, phrase in [({"fault.drop_probability": 1.5}, "fault.drop_probability: must be in [0, 1]"),
                        ({"fault.motor_side": "middle"}, "fault.motor_side: must be one of"),
                        ({"fault.burst_frames": 0}, "fault.burst_frames")]:
        with pytest.raises(ValueError, match=phrase.replace("[", r"\[").replace("]", r"\]")):
            apply_axes(RunConfig(get_scenario("straight")), bad)
