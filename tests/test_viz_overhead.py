"""twin/viz/overhead.py: the overhead view puts each car where its pose says, its trails grow over the
run, the camera's field of view is the model's, and the scale bar is a round length."""
import math

import numpy as np
import pytest

from twin.sim.physics import TwinPhysics
from twin.sim.pose import Pose2D
from twin.sim.world import WorldOptions
from twin.viz.overhead import (
    FOLLOWER_COLOR,
    LEADER_COLOR,
    Track,
    draw_trail,
    legend_entries,
    onboard_view_deg,
    overhead_image,
    scale_bar_m,
    view_of_run,
)

SIZE_PX = (300, 280)


@pytest.fixture(scope="module")
def physics():
    return TwinPhysics.from_world(WorldOptions(), own_model=True)


def _tracks(n=40):
    t = np.linspace(0.0, 4.0, n)
    follower = Track("follower", t, np.linspace(-1.0, 0.6, n), np.full(n, -0.5), FOLLOWER_COLOR, 4)
    leader = Track("truck", t, np.linspace(-0.4, 1.2, n), 0.4 * np.sin(t), LEADER_COLOR)
    return follower, leader


def test_the_view_is_the_models_camera():
    model = TwinPhysics.from_world().model.ptr
    left, right = onboard_view_deg(model)
    # follower.xml: f = 86.13 px, principal point 8.14 px right of the 80 px frame's centre (README: 49.5 deg).
    assert left == pytest.approx(-math.degrees(math.atan(48.14 / 86.13)), abs=0.01)
    assert right == pytest.approx(math.degrees(math.atan(31.86 / 86.13)), abs=0.01)
    assert right - left == pytest.approx(49.5, abs=0.1)


def test_scale_bar_is_round_and_at_most_a_fifth_of_the_view():
    for width_m in (0.7, 2.9, 3.0, 9.99, 40.0):
        bar = scale_bar_m(width_m)
        mantissa = bar / 10 ** math.floor(math.log10(bar))
        assert round(mantissa, 9) in (1.0, 2.0, 5.0) and width_m / 10 < bar <= width_m / 5


def test_the_render_puts_the_follower_where_to_px_says(physics):
    follower, leader = _tracks()
    view = view_of_run(physics, (follower, leader), SIZE_PX)
    try:
        pose = Pose2D(0.3, -0.5, 0.0)
        image = view.render(pose, Pose2D(1.2, 0.4, 90.0), False).astype(int)
        yellow = (image[..., 0] > 150) & (image[..., 1] > 120) & (image[..., 2] < 80)  # the follower's yellow deck
        rows, cols = np.nonzero(yellow)
        assert len(rows) > 30
        expected = view.to_px(np.array([[pose.x_m, pose.y_m]]))[0]
        assert abs(cols.mean() - expected[0]) < 6 and abs(rows.mean() - expected[1]) < 6
        # every point of both tracks is inside the frame
        for track in (follower, leader):
            px = view.to_px(np.stack([track.x_m, track.y_m], axis=1))
            assert (px >= 0).all() and (px[:, 0] < SIZE_PX[1]).all() and (px[:, 1] < SIZE_PX[0]).all()
    finally:
        view.close()


def test_trails_grow_and_fade(physics):
    follower, leader = _tracks()
    view = view_of_run(physics, (follower, leader), SIZE_PX)
    try:
        base = view.render(Pose2D(-2.5, 2.5, 0.0), Pose2D(-2.5, 2.0, 0.0), False)  # both cars out of view
        counts = []
        for now_s in (0.5, 2.0, 4.0):
            image = base.copy()
            draw_trail(image, follower, view, now_s)
            counts.append(int((np.abs(image.astype(int) - base).sum(axis=2) > 30).sum()))
        assert counts[0] < counts[1] < counts[2]
        image = base.copy()
        draw_trail(image, follower, view, 4.0)
        start, end = view.to_px(np.array([[follower.x_m[1], -0.5], [follower.x_m[-2], -0.5]]))
        old = image[int(round(start[1])), int(round(start[0]))].astype(int)
        new = image[int(round(end[1])), int(round(end[0]))].astype(int)
        assert np.abs(new - FOLLOWER_COLOR).sum() < 40 < np.abs(old - FOLLOWER_COLOR).sum()  # the old end faded
    finally:
        view.close()


def test_overhead_image_draws_the_view_wedge_and_the_sheet(physics):
    follower, leader = _tracks()
    view = view_of_run(physics, (follower, leader), SIZE_PX)
    try:
        pose, truck = Pose2D(-0.8, -0.5, 0.0), Pose2D(0.2, -0.5, 0.0)
        plain = view.render(pose, truck, False).astype(int)
        args = dict(now_s=0.0, tracks=(), legend=legend_entries((follower, leader), True))
        seen = overhead_image(view, pose, truck, seen=True, sheet_raised=False, **args).astype(int)
        raised = overhead_image(view, pose, truck, seen=False, sheet_raised=True, **args).astype(int)
        ahead = view.to_px(np.array([[pose.x_m + 0.8, pose.y_m + 0.25]]))[0].round().astype(int)
        behind = view.to_px(np.array([[pose.x_m - 0.4, pose.y_m - 0.3]]))[0].round().astype(int)
        assert seen[ahead[1], ahead[0], 2] > plain[ahead[1], ahead[0], 2] + 15  # the view tints the floor blue
        assert np.array_equal(seen[behind[1], behind[0]], plain[behind[1], behind[0]])
        x, y = view.to_px(np.array([[truck.x_m, truck.y_m]]))[0].round().astype(int)
        near = (slice(y - 40, y + 40), slice(x - 40, x + 40))  # round the truck, away from the legend's swatch

        def magenta(image):
            return int(((image[..., 0] > 200) & (image[..., 1] < 120) & (image[..., 2] > 200))[near].sum())
        assert magenta(raised) > 40 and magenta(seen) == 0  # the sheet's outline, only when raised
    finally:
        view.close()
