"""twin/sim/leader_path_file.py: leader_path.csv round trips and refuses bad files in one line."""
import numpy as np
import pytest

from twin.sim.leader_path_file import LeaderPath, read_leader_path


def test_leader_path_csv_round_trips_exactly(tmp_path):
    path = LeaderPath(np.array([0.0, 0.1, 0.2]), np.array([1.0, 1.01, 1.13]), np.array([0.0, 0.01 / 3, 0.02]),
                      np.array([0.0, 10.0, 179.5]), np.array([True, False, True]))
    path.write_csv(tmp_path / "leader_path.csv")
    back = read_leader_path(tmp_path / "leader_path.csv")
    for name in ("t_s", "x_m", "y_m", "yaw_deg", "seen"):
        assert getattr(back, name).tolist() == getattr(path, name).tolist()
    assert path.pose_at(0.05) == pytest.approx((1.005, 0.01 / 6, 5.0))


@pytest.mark.parametrize("text, message", [
    ("t_s,x_m\n", "the header must be"),
    ("t_s,x_m,y_m,yaw_deg,source\n0,1,2,3,seen\n0.1,x,2,3,seen\n", ":3: column 'x_m'"),
    ("t_s,x_m,y_m,yaw_deg,source\n0,1,2,3,seen\n0.1,1,2,3,guessed\n", "column 'source'"),
    ("t_s,x_m,y_m,yaw_deg,source\n0,1,2,3,seen\n0,1,2,3,seen\n", "increasing"),
    ("t_s,x_m,y_m,yaw_deg,source\n0,1,2,3,seen\n", ">= 2 rows"),
    ("t_s,x_m,y_m,yaw_deg,source\n0,1,2,3,seen\n0.1,9,2,3,seen\n", r":3: x_m, y_m \(9, 2\) is outside the room"),
    ("t_s,x_m,y_m,yaw_deg,source\n0,1,2,3,seen\n0.1,1.5,2,3,seen\n", ":3: the truck would move at 5 m/s"),
])
def test_a_bad_leader_path_file_is_one_line_naming_it(tmp_path, text, message):
    (tmp_path / "p.csv").write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        read_leader_path(tmp_path / "p.csv")
    assert str(tmp_path / "p.csv") in str(err.value) and "\n" not in str(err.value)


def test_the_path_driver_puts_the_truck_where_the_path_says():
    from twin.sim.leader import PathDriver
    path = LeaderPath(np.array([0.0, 0.1, 0.2]), np.array([0.0, 1.0, 2.0]), np.zeros(3),
                      np.array([170.0, -170.0, -160.0]), np.ones(3, bool))
    driver = PathDriver(path)
    driver.step(None, 0.0, 0.05)
    assert tuple(driver.pose) == pytest.approx((0.5, 0.0, -180.0))  # across +-180 the short way round
    driver.step(None, 0.05, 0.05)
    assert tuple(driver.pose) == (1.0, 0.0, -170.0)  # a row's own values, exactly
