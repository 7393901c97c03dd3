"""calibration/runs/leader_path_rebuild.py: the truck's path from sightings, checked on paths of known geometry."""
import math

import numpy as np
import pytest

from calibration.runs.leader_path_rebuild import arc, reconstruct, sightings


def test_sightings_put_the_ball_where_eq2_says():
    # camera at (1, 2) looking along +y; a ball 0.5 m away, 90 deg clockwise (to its right) is at +x
    x, y = sightings(np.array([1.0]), np.array([2.0]), np.array([90.0]), np.array([0.5]), np.array([90.0]))
    assert (x[0], y[0]) == pytest.approx((1.5, 2.0))


def test_an_arc_through_known_ends_is_found_exactly():
    radius, turned = 0.8, math.radians(150)
    start, heading = np.array([0.0, 0.0]), 0.3
    centre = start + radius * np.array([-math.sin(heading), math.cos(heading)])  # turning left
    end_heading = heading + turned
    end = centre + radius * np.array([math.sin(end_heading), -math.cos(end_heading)])
    length, curvature, start_heading = arc(start, heading, end, end_heading)
    assert length == pytest.approx(radius * turned)
    assert curvature == pytest.approx(1 / radius)
    assert start_heading == pytest.approx(heading)


def _u_turn(t_s):
    """A truck at 0.3 m/s: 1 m straight along +x, then a left half circle of radius 0.5 m, then back."""
    s = 0.3 * t_s
    straight = np.minimum(s, 1.0)
    on_arc = np.clip(s - 1.0, 0.0, math.pi * 0.5)
    back = np.maximum(s - 1.0 - math.pi * 0.5, 0.0)
    phi = on_arc / 0.5
    x = straight + 0.5 * np.sin(phi) - back
    y = 0.5 - 0.5 * np.cos(phi) + 0.0 * back
    y = np.where(back > 0, 1.0, y)
    yaw = np.degrees(np.where(back > 0, math.pi, phi))
    return x, y, yaw


def test_a_u_turn_hidden_for_2_s_is_filled_within_2_cm():
    t_s = np.arange(0.0, 12.0, 0.1)
    x, y, yaw = _u_turn(t_s)
    ball_ahead = 0.02
    bx, by = x + ball_ahead * np.cos(np.radians(yaw)), y + ball_ahead * np.sin(np.radians(yaw))
    cam = np.array([-0.6, 0.5])  # a follower standing still, looking along +x
    d = np.stack([bx - cam[0], by - cam[1]])
    range_m = np.hypot(*d)
    angle_deg = -np.degrees(np.arctan2(d[1], d[0]))  # clockwise of the camera's heading (0 deg)
    visible = ~((t_s > 5.0) & (t_s < 7.0))  # blind in the middle of the turn
    n = len(t_s)
    path = reconstruct(t_s, np.full(n, cam[0]), np.full(n, cam[1]), np.zeros(n), visible, range_m, angle_deg,
                       ball_ahead)
    err = np.hypot(path.x_m - x, path.y_m - y)
    assert path.seen.tolist() == visible.tolist()
    assert err[visible].max() < 0.01
    assert err[~visible].max() < 0.02
    # a straight line across the gap misses the turn's apex by more than three times as much
    t0, t1 = np.flatnonzero(~visible)[[0, -1]] + [-1, 1]
    frac = (t_s[~visible] - t_s[t0]) / (t_s[t1] - t_s[t0])
    chord = np.hypot(x[t0] + frac * (x[t1] - x[t0]) - x[~visible], y[t0] + frac * (y[t1] - y[t0]) - y[~visible])
    assert err[~visible].max() < chord.max() / 3



def test_a_gap_the_camera_did_not_see_is_filled_out_of_its_view():
    """A truck driving along one ray of the view, 1 deg inside its left edge; the log says it was not
    seen in the middle: the fill bends out of the view instead of running straight along the ray."""
    t_s = np.arange(0.0, 4.0, 0.1)
    s = 1.2 - 0.2 * t_s  # metres along the ray at -27.9 deg (1.3 deg inside the edge at -29.2)
    ray = math.radians(27.9)
    x, y = s * math.cos(ray), s * math.sin(ray)
    n, zeros = len(t_s), np.zeros(len(t_s))
    gap = (t_s > 1.45) & (t_s < 2.55)
    visible, range_m, angle_deg = ~gap, s, np.full(n, -27.9)
    view = (-29.2, 20.3)
    straight = reconstruct(t_s, zeros, zeros, zeros, visible, range_m, angle_deg, 0.0)
    bent = reconstruct(t_s, zeros, zeros, zeros, visible, range_m, angle_deg, 0.0, view_deg=view)

    def in_view(path):
        az = -np.degrees(np.arctan2(path.y_m, path.x_m))
        return int(np.sum((az[gap] >= view[0]) & (az[gap] <= view[1])))

    assert np.hypot(straight.x_m - x, straight.y_m - y)[gap].max() < 0.01 and in_view(straight) == gap.sum()
    assert in_view(bent) <= gap.sum() // 3  # most of the unseen frames are out of the view
    assert bent.x_m[~gap].tolist() == straight.x_m[~gap].tolist()  # the seen part is not touched
    hidden = reconstruct(t_s, zeros, zeros, zeros, visible, range_m, angle_deg, 0.0, view_deg=view, hidden=gap)
    assert hidden.x_m.tolist() == straight.x_m.tolist()  # a ball behind the sheet stays where it was going


def test_a_truck_that_outran_the_view_and_stopped_is_filled_with_a_stop():
    """The toy's binary throttle: the truck runs left out of a slowly turning camera's view at 0.8 m/s,
    stops for 0.6 s, goes on at 0.2 m/s and is caught again. One arc at constant speed lags behind it
    and stays in view; driving at the start's speed, stopping, then at the end's keeps it out of view."""
    t_s = np.arange(0.0, 4.0, 0.1)
    y = np.where(t_s < 0.8, 0.4 + 0.8 * t_s, np.where(t_s < 1.4, 1.04, 1.04 + 0.2 * (t_s - 1.4)))
    x, zeros = np.ones_like(t_s), np.zeros_like(t_s)
    yaw = 10.0 * t_s  # the camera at the origin pivots left at 10 deg/s
    angle = yaw - np.degrees(np.arctan2(y, x))  # clockwise of the camera's heading (Eq. 2)
    view = (-29.2, 20.3)
    visible = angle >= view[0]
    gap = ~visible
    assert gap.sum() == 18  # 0.3 to 2.0 s

    def in_view(path):
        az = yaw - np.degrees(np.arctan2(path.y_m, path.x_m))
        return int(np.sum(az[gap] >= view[0]))

    constant = reconstruct(t_s, zeros, zeros, yaw, visible, np.hypot(x, y), angle, 0.0)
    stopped = reconstruct(t_s, zeros, zeros, yaw, visible, np.hypot(x, y), angle, 0.0, view_deg=view)
    assert in_view(constant) == 6 and in_view(stopped) == 0
    err_constant, err_stopped = (np.hypot(p.x_m - x, p.y_m - y)[gap].max() for p in (constant, stopped))
    assert err_stopped < 0.15 < 0.25 < err_constant  # measured: 0.127 m against 0.297 m
