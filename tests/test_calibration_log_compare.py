"""calibration/runs/log_compare.py: frame-by-frame comparison of two logs, on hand-made logs and a real run."""
import math

import numpy as np
import pytest

from calibration.runs.log_compare import compare_logs
from controller.runlog import load_run


def _log(visible, range_m, angle_deg, left, right, t_s=None):
    n = len(visible)
    return {"t_s": np.arange(n) * 0.1 if t_s is None else np.asarray(t_s), "visible": np.array(visible, bool),
            "range_m": np.array(range_m, float), "angle_deg": np.array(angle_deg, float),
            "duty_left": np.array(left, float), "duty_right": np.array(right, float)}


def test_hand_worked_differences():
    real = _log([1, 1, 0, 1], [1.0, 0.8, 0.0, 0.6], [0, 2, 0, -2], [1, 1, 0, 0.5], [1, 1, 0, 0.5])
    twin = _log([1, 0, 0, 1], [1.1, 0.0, 0.0, 0.5], [1, 0, 0, -1], [1, 0, 0, 0.5], [1, 0.2, 0, 0.8])
    c = compare_logs(real, twin)
    assert c.visibility_agreement == 0.75
    assert c.both_visible.tolist() == [True, False, False, True]
    assert c.rms("range_m") == pytest.approx(0.1)
    assert c.rms("angle_deg") == pytest.approx(1.0)
    assert c.rms("duty_right") == pytest.approx(math.sqrt(0.09 / 2))
    assert c.final_range_m("real") == 0.6 and c.final_range_m("twin") == 0.5
    assert c.twin_blind == [(0.1, pytest.approx(0.3))]


def test_a_recorded_run_against_itself_is_the_zero(real_runs, tmp_path):
    log = load_run(real_runs / "leftTurnKalman").log
    c = compare_logs(log, log)
    summary = c.summary()
    assert summary["visibility_agreement"] == 1.0
    assert all(summary[k] == 0.0 for k in ("rms_range_m", "rms_angle_deg", "rms_duty_left", "rms_duty_right"))
    assert summary["real_blind_spans"] == summary["twin_blind_spans"]
    start, length = summary["real_blind_spans"][0]
    assert (start, round(length, 2)) == (4.33, 2.38)  # the left turn: frames 44-76 blind (README: about 4.3-6.9 s)
    c.write_csv(tmp_path / "compare.csv")
    lines = (tmp_path / "compare.csv").read_text().splitlines()
    assert len(lines) == 92 and lines[0].startswith("t_s,real_visible,twin_visible,real_range_m")


def test_logs_of_other_frames_are_refused():
    a = _log([1, 1], [1, 1], [0, 0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="2 and 3 frames"):
        compare_logs(a, _log([1, 1, 1], [1] * 3, [0] * 3, [0] * 3, [0] * 3))
    with pytest.raises(ValueError, match="frame times differ"):
        compare_logs(a, _log([1, 1], [1, 1], [0, 0], [0, 0], [0, 0], t_s=[0.0, 0.2]))
