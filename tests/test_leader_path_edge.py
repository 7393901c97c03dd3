"""calibration/runs/leader_path_rebuild.py at the image's edge: the ball's whole disc, and sightings cut by the edge.

The truth is simulated here independently of the module: the ball's disc (its angular radius asin(r / D)) cut by
the edge's line leaves a circular segment, whose area share q gives the logged range d / sqrt(q) (Eq. 14: area ~
range^-2) and whose centroid gives the logged angle (Eq. 13).
"""
import math

import numpy as np
import pytest

from calibration.runs.leader_path_rebuild import AREA_BAND_FRAC, cut_centre_deg, edge_cut, reconstruct

VIEW_DEG = (-29.2, 20.3)
"""The flown car's image azimuths, Eq. 13 (beta_0 and beta_0 + 100 alpha_x)."""
BALL_M = 0.07
SEEN_SHARE = 0.25
"""The test camera sees the ball while at least this share of its disc is in the image."""


def _observe(yaw_deg, ball_x_m, ball_y_m):
    """For a camera at the origin: (share of the disc in view, logged range, logged angle, true azimuth, radius)."""
    dist_m = np.hypot(ball_x_m, ball_y_m)
    az_deg = yaw_deg - np.degrees(np.arctan2(ball_y_m, ball_x_m))
    rho_deg = np.degrees(np.arcsin(BALL_M / 2 / dist_m))
    share, centroid_deg = np.ones(len(dist_m)), az_deg.copy()
    for i in range(len(dist_m)):
        for edge, inward in ((VIEW_DEG[0], 1.0), (VIEW_DEG[1], -1.0)):
            h = -inward * (az_deg[i] - edge) / rho_deg[i]  # the edge's line from the centre, in radii, + outward
            if h <= -1.0:
                continue  # the whole disc is inside this edge
            if h >= 1.0:
                share[i] = 0.0
                continue
            area = math.acos(h) - h * math.sqrt(1.0 - h * h)  # the unit disc's part beyond the line x = h
            share[i] = area / math.pi
            centroid_deg[i] = az_deg[i] + inward * rho_deg[i] * (2.0 / 3.0) * (1.0 - h * h) ** 1.5 / area
    range_m = np.where(share > 0, dist_m / np.sqrt(np.maximum(share, 1e-12)), np.inf)
    return share, range_m, centroid_deg, az_deg, rho_deg


def _outran_the_view():
    """A camera pivoting left at 10 deg/s; the ball runs left at 0.8 m/s out of its view, stops 0.6 s and goes on
    at 0.2 m/s until the camera catches it: lost at the left edge at 0.4 s, seen again at 2.0 s."""
    t_s = np.round(np.arange(0.0, 4.0, 0.1), 10)
    y_m = np.where(t_s < 0.8, 0.4 + 0.8 * t_s, np.where(t_s < 1.4, 1.04, 1.04 + 0.2 * (t_s - 1.4)))
    x_m, yaw_deg = np.ones_like(t_s), 10.0 * t_s
    return t_s, x_m, y_m, yaw_deg, _observe(yaw_deg, x_m, y_m)


def _rebuild(t_s, yaw_deg, visible, range_m, angle_deg, **kw):
    zeros = np.zeros_like(t_s)
    return reconstruct(t_s, zeros, zeros, yaw_deg, visible, np.where(visible, range_m, np.inf),
                       np.where(visible, angle_deg, np.nan), 0.0, ball_diameter_m=BALL_M, **kw)


def _disc(path, yaw_deg):
    """The rebuilt ball's azimuth and angular radius from the camera at the origin."""
    az_deg = yaw_deg - np.degrees(np.arctan2(path.y_m, path.x_m))
    return az_deg, np.degrees(np.arcsin(BALL_M / 2 / np.hypot(path.x_m, path.y_m)))


def test_the_blind_span_keeps_the_whole_disc_out_of_view():
    t_s, x_m, y_m, yaw_deg, (share, range_m, angle_deg, _, _) = _outran_the_view()
    visible = share >= SEEN_SHARE
    blind = ~visible
    assert np.flatnonzero(blind).tolist() == list(range(4, 20))  # 0.4-1.9 s
    path = _rebuild(t_s, yaw_deg, visible, range_m, angle_deg, view_deg=VIEW_DEG)
    az_deg, rho_deg = _disc(path, yaw_deg)
    assert np.all(az_deg[blind] + rho_deg[blind] < VIEW_DEG[0])  # no part of the disc in the image
    err_m = np.hypot(path.x_m - x_m, path.y_m - y_m)
    assert err_m[blind].max() < 0.2  # measured 0.139 m (taking the cut sightings as centres: 0.312 m)
    assert err_m[visible].max() < 0.06  # measured 0.041 m (as centres: 0.214 m)


def test_an_edge_cut_sighting_is_a_bound_not_the_centre():
    t_s, x_m, y_m, yaw_deg, (share, range_m, angle_deg, true_az_deg, _) = _outran_the_view()
    visible = share >= SEEN_SHARE
    # cut by more than Eq. 15's area band: the last sighting before the loss and the first two after it
    assert np.flatnonzero(visible & (share < 1 - AREA_BAND_FRAC)).tolist() == [3, 20, 21]
    cut = edge_cut(visible, np.where(visible, range_m, 1.0), np.where(visible, angle_deg, 0.0), VIEW_DEG, BALL_M)
    assert np.flatnonzero(cut).tolist() == [3, 20, 21] and set(cut[[3, 20, 21]]) == {-1}
    assert 0.9 < share[22] < 1.0 and cut[22] == 0  # a little cut, within the band: still a centre
    path = _rebuild(t_s, yaw_deg, visible, range_m, angle_deg, view_deg=VIEW_DEG)
    # 3 and 21 sit next to a whole sighting, which gives the disc's whole area: their centres are solved; 20
    # (its neighbours unseen and cut) is left to the gap's fill as a bound
    filled = np.zeros(len(t_s), bool)
    filled[20] = True
    assert path.seen.tolist() == (visible & ~filled).tolist()
    az_deg, rho_deg = _disc(path, yaw_deg)
    for i in (3, 20, 21):
        # the disc straddles the edge, its centre no further in than the part that was seen, nor than a whole
        # disc just touching the edge
        assert VIEW_DEG[0] - rho_deg[i] <= az_deg[i] <= min(angle_deg[i], VIEW_DEG[0] + rho_deg[i])
        assert angle_deg[i] > true_az_deg[i]  # the seen part's centroid lies inside the true centre
        taken_as_centre = np.radians(yaw_deg[i] - angle_deg[i])
        naive_m = math.hypot(range_m[i] * math.cos(taken_as_centre) - x_m[i],
                             range_m[i] * math.sin(taken_as_centre) - y_m[i])
        # measured 0.040, 0.046, 0.028 m against 0.84, 0.67, 0.26 m taken as centres
        assert math.hypot(path.x_m[i] - x_m[i], path.y_m[i] - y_m[i]) < min(0.06, naive_m / 4)
    assert abs(az_deg[21] - true_az_deg[21]) < 0.1  # solved from its neighbour's area: measured 0.003 deg


@pytest.mark.parametrize("side", [-1, 1])
def test_the_cut_discs_centre_is_solved_from_the_share_in_view(side):
    """Against the disc's area counted on a fine grid: the share inside the edge for the solved centre."""
    edge, rho = VIEW_DEG[0] if side < 0 else VIEW_DEG[1], 2.0
    assert cut_centre_deg(0.5, edge, side, rho) == pytest.approx(edge)  # half in view: the centre on the edge
    assert cut_centre_deg(1.0, edge, side, rho) == pytest.approx(edge - side * rho)  # a whole disc touching it
    assert cut_centre_deg(0.0, edge, side, rho) == pytest.approx(edge + side * rho)  # the last sliver gone
    grid = np.linspace(-1.0, 1.0, 2001)
    gx, gy = np.meshgrid(grid, grid)
    disc = gx ** 2 + gy ** 2 <= 1.0
    for share in (0.2, 0.35, 0.7):
        centre = cut_centre_deg(share, edge, side, rho)
        az = centre + rho * gx  # the disc's azimuths
        inside = disc & ((az >= edge) if side < 0 else (az <= edge))
        assert inside.sum() / disc.sum() == pytest.approx(share, abs=2e-3)


def test_a_run_without_edge_losses_rebuilds_as_before():
    """Sightings well inside the view and a gap behind the sheet: the view changes nothing, to the last bit."""
    t_s = np.round(np.arange(0.0, 4.0, 0.1), 10)
    x_m, y_m = 0.9 + 0.1 * t_s, 0.2 * np.sin(t_s)
    yaw_deg = 2.0 * t_s
    share, range_m, angle_deg, _, _ = _observe(yaw_deg, x_m, y_m)
    assert share.min() == 1.0 and angle_deg.min() > VIEW_DEG[0] + 10
    sheet = (t_s > 1.45) & (t_s < 2.25)
    visible = ~sheet
    cut = edge_cut(visible, range_m, angle_deg, VIEW_DEG, BALL_M)
    assert not cut.any()
    plain = _rebuild(t_s, yaw_deg, visible, range_m, angle_deg)
    with_view = _rebuild(t_s, yaw_deg, visible, range_m, angle_deg, view_deg=VIEW_DEG, hidden=sheet)
    for column in ("t_s", "x_m", "y_m", "yaw_deg", "seen"):
        assert getattr(with_view, column).tolist() == getattr(plain, column).tolist()
    assert np.hypot(plain.x_m - x_m, plain.y_m - y_m).max() < 0.05


def test_a_full_disc_touching_the_edge_is_a_centre():
    """The disc about the centroid reaches past the edge, but its area is its neighbours': not cut."""
    range_m = np.array([0.9, 0.9, 0.9])
    angle_deg = np.array([-26.0, -27.5, -26.5])  # asin(0.035 / 0.9) = 2.23 deg: frame 1 reaches -29.73
    visible = np.ones(3, bool)
    assert not edge_cut(visible, range_m, angle_deg, VIEW_DEG, BALL_M).any()
    longer = range_m * np.array([1.0, 1 / math.sqrt(0.7), 1.0])  # 30 % of its area lost
    assert edge_cut(visible, longer, angle_deg, VIEW_DEG, BALL_M).tolist() == [0, -1, 0]
    mirrored = edge_cut(visible, longer, VIEW_DEG[1] - (angle_deg - VIEW_DEG[0]), VIEW_DEG, BALL_M)
    assert mirrored.tolist() == [0, 1, 0]  # the same at the right edge


@pytest.mark.parametrize("diameter", [0.0, -0.07, math.nan, math.inf, True, "0.07"])
def test_a_bad_ball_diameter_is_refused_in_one_line(diameter):
    t_s = np.array([0.0, 0.1, 0.2])
    with pytest.raises(ValueError, match="ball diameter") as err:
        reconstruct(t_s, np.zeros(3), np.zeros(3), np.zeros(3), np.ones(3, bool), np.ones(3), np.zeros(3), 0.0,
                    ball_diameter_m=diameter)
    assert "\n" not in str(err.value)
