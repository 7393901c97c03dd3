"""twin/run_summary.py: the spans without the ball and the longest of them, by hand."""
import numpy as np
import pytest

from twin.run_summary import blind_spans, longest_blind_s


def test_blind_spans_run_to_the_next_frame_that_sees_the_ball_or_to_the_last_frame():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    visible = np.array([1, 0, 0, 1, 1, 0, 0], bool)
    assert blind_spans(t, visible) == [(0.1, 0.3), (0.5, 0.6)]
    assert blind_spans(t, np.ones(7, bool)) == []
    assert longest_blind_s(t, visible) == pytest.approx(0.2)
    assert longest_blind_s(t, np.ones(7, bool)) == 0.0
