"""twin/sim/leader.py: the truck's pulsed throttle and steering (Section III, VII)."""
import pytest

from twin.sim.leader import LeaderCommand, LeaderDriver, TruckSpec
from twin.sim.physics import Pose2D, TwinPhysics


@pytest.fixture(scope="module")
def physics() -> TwinPhysics:
    return TwinPhysics.from_world()


@pytest.fixture(scope="module")
def spec(physics) -> TruckSpec:
    return TruckSpec.from_physics(physics)


def test_pulsed_throttle_reaches_the_mean_speed(spec):
    driver = LeaderDriver(spec, Pose2D(0.0, 0.0, 0.0))
    driver.step(lambda t: LeaderCommand(0.3), 0.0, 2.0)
    x0 = driver.x_m
    driver.step(lambda t: LeaderCommand(0.3), 2.0, 4.0)
    assert (driver.x_m - x0) / 4.0 == pytest.approx(0.3, rel=0.08)
    assert driver.y_m == pytest.approx(0.0) and driver.yaw_rad == pytest.approx(0.0)


def test_pulsed_steering_reaches_the_turn_radius(spec):
    driver = LeaderDriver(spec, Pose2D(0.0, 0.0, 0.0))
    command = LeaderCommand(0.3, 0.8)
    driver.step(lambda t: command, 0.0, 2.0)
    yaw0 = driver.yaw_rad
    driver.step(lambda t: command, 2.0, 4.0)
    radius_m = 0.3 * 4.0 / (driver.yaw_rad - yaw0)
    assert radius_m == pytest.approx(0.8, rel=0.15)


def test_reverse_and_stop(spec):
    driver = LeaderDriver(spec, Pose2D(0.0, 0.0, 0.0))
    driver.step(lambda t: LeaderCommand(-0.2), 0.0, 3.0)
    assert driver.x_m < -0.3
    driver.step(lambda t: LeaderCommand(), 3.0, 2.0)
    assert abs(driver.speed_mps) < 0.01
