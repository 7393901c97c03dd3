"""twin/__init__.py: the public names load on first use, and one call renders a frame of two poses."""
import subprocess
import sys

import numpy as np

from controller.perception import detect
from tests.conftest import REPO
from twin.sim.pose import Pose2D


def test_import_twin_and_its_scenario_lookup_load_no_mujoco():
    code = ("import sys, twin\n"
            "assert twin.get_scenario('circle').name == 'circle' and 'left-turn-2019' in twin.SCENARIOS\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_render_onboard_sees_the_ball_of_a_truck_ahead_and_not_of_one_behind():
    import twin

    follower = Pose2D(0.0, 0.0, 0.0)
    ahead = twin.render_onboard(follower, Pose2D(0.9, 0.0, 0.0))
    behind = twin.render_onboard(follower, Pose2D(-0.9, 0.0, 0.0))
    assert ahead.shape == (60, 80, 3) and ahead.dtype == np.uint8
    seen, unseen = detect(ahead), detect(behind)
    assert seen.visible and not unseen.visible
    assert 0.5 < seen.range_m < 1.5  # Eq. 14 of the paper preset, for a ball about 0.7 m from the camera


def test_render_overhead_is_one_view_of_the_given_size():
    import twin

    view = twin.render_overhead(Pose2D(0.0, 0.0, 0.0), Pose2D(0.9, 0.0, 0.0), size_px=(120, 160))
    assert view.shape == (120, 160, 3) and view.dtype == np.uint8 and view.std() > 0
