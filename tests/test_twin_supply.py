"""twin/sim/supply.py: the battery, the L293D and the four motors' terminal volts (Section III)."""
import pytest

from twin.sim.supply import DriveState, Supply, terminal_volts

R_OHM = 14.5


def _supply(resistance_ohm=1.7, on_enable=False):
    return Supply(9.0, resistance_ohm, 3.0, on_enable)


@pytest.mark.parametrize("on_enable", [False, True])
def test_without_load_the_bus_is_the_battery_less_the_bridge(on_enable):
    state = DriveState()
    back_emf = [6.0, 6.0, 6.0, 6.0]  # the motors at their free speed at 6 V: no current
    volts = terminal_volts(_supply(on_enable=on_enable), R_OHM, [1.0] * 4, back_emf, state)
    assert state.bus_v == pytest.approx(6.0) and state.battery_a == pytest.approx(0.0)
    assert volts == pytest.approx([6.0] * 4)


def test_slow_decay_is_the_time_average_voltage_and_the_battery_sags_with_the_current():
    state = DriveState()
    duties, back_emf = [0.5, 0.5, 1.0, 1.0], [0.0] * 4
    volts = terminal_volts(_supply(), R_OHM, duties, back_emf, state)
    assert volts == pytest.approx([0.5 * state.bus_v] * 2 + [state.bus_v] * 2)
    current = sum(d * (v - e) / R_OHM for d, v, e in zip(duties, volts, back_emf))  # drawn while enabled
    assert state.battery_a == pytest.approx(current)
    assert state.bus_v == pytest.approx(6.0 - 1.7 * current)


def test_four_stalled_motors_sag_the_bus_more_than_two():
    two, four = DriveState(), DriveState()
    terminal_volts(_supply(), R_OHM, [0.0, 0.0, 1.0, 1.0], [0.0] * 4, two)
    terminal_volts(_supply(), R_OHM, [1.0] * 4, [0.0] * 4, four)
    assert 6.0 > two.bus_v > four.bus_v > 4.0


def test_fast_decay_gives_the_mean_current_and_never_brakes():
    state = DriveState()
    back_emf = [2.0, 7.0, 0.0, 1.0]  # the second motor is overrun beyond the bus; the fourth is disabled
    volts = terminal_volts(_supply(on_enable=True), R_OHM, [0.5, 0.5, 0.5, 0.0], back_emf, state)
    assert volts[1] == 7.0 and volts[3] == 1.0  # no current: terminal voltage = back-EMF
    assert volts[0] == pytest.approx(2.0 + 0.5 * (state.bus_v - 2.0))  # torque of the mean current
    assert state.battery_a == pytest.approx(0.5 * ((state.bus_v - 2.0) + state.bus_v) / R_OHM)


def test_slow_decay_brakes_a_motor_at_duty_0():
    volts = terminal_volts(_supply(), R_OHM, [0.0, 0.0, 1.0, 1.0], [3.0, 3.0, 0.0, 0.0], DriveState())
    assert volts[:2] == [0.0, 0.0]  # shorted between pulses: the back-EMF drives a braking current
