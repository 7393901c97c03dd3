"""calibration/runs/domain_gap.py: the twin's frames against the recorded runs' (make bench's table)."""
import math

import numpy as np
import pytest

from calibration.runs.domain_gap import frame_stats, table


def test_domain_gap_statistics_of_frames_worked_by_hand():
    """Six identical frames: grey texture, a 10x10 white block, a 4x4 yellow ball 0.7 m away."""
    rng = np.random.default_rng(3)
    grey = rng.integers(60, 140, size=(60, 80), dtype=np.uint8)
    frame = np.repeat(grey[:, :, None], 3, axis=2)  # r = g = b: yellow score 0
    frame[0:10, 0:10] = 255
    frame[28:32, 38:42] = (255, 255, 0)  # yellow score 1 (Eq. 9)
    frames = np.stack([frame] * 6)
    stats = frame_stats("hand", frames, np.arange(6) * 0.1, np.full(6, 0.7))
    assert stats.frames == 6
    assert stats.image_mean == pytest.approx(frame.sum() / frame.size)
    assert stats.saturated_pct == pytest.approx(100 * 100 / 4800)
    assert stats.ball_rgb == (255.0, 255.0, 0.0)
    assert math.isnan(stats.ball_green_slope)  # every frame alike: no slope
    bin_07 = 1  # 0.55-0.75 m
    assert stats.peak_by_range[bin_07] == pytest.approx(1.0)
    assert stats.area_px_by_range[bin_07] == 16 and math.isnan(stats.area_px_by_range[0])
    assert stats.paper_range_ratio == pytest.approx(0.59 / math.sqrt(100 * 16 / 4800) / 0.7)
    assert stats.flown_range_ratio == pytest.approx(0.5927 / math.sqrt(100 * 16 / 4800) / 0.7)
    # the 4x4 block above half the peak (its grey background scores 0): a disc of 16 px, 2 sqrt(16 / pi) across,
    # centred 8.1 px left of the axis of the pinhole whose image spans -29.18 to +20.31 deg (Eq. 13, flown2019)
    left, right = math.radians(29.1764), math.radians(49.489 - 29.1764)
    focal = 80 / (math.tan(left) + math.tan(right))
    off_axis = math.atan((focal * math.tan(left) - 40.0) / focal)
    diameter_px = 2 * math.sqrt(16 / math.pi) * math.cos(off_axis) ** 1.5  # its image grew by 1 / cos^3
    disc_m = 0.035 / math.sin(math.atan(diameter_px / 2 / focal))
    assert stats.disc_range_ratio == pytest.approx(disc_m / 0.7)
    assert stats.odometry_ncc == pytest.approx(1.0) and stats.odometry_confident_pct == 100.0
    text = table([stats])
    assert ("| ball median RGB (mask) | 255 255 0 |" in text and "| ball green vs frame mean, slope | - |" in text
            and "| peak score p_p, 0.3-0.55 m | - |" in text)


def test_domain_gap_refuses_a_bad_run_folder_in_one_line(tmp_path, capsys):
    from calibration.runs.domain_gap import main

    (tmp_path / "run").mkdir()
    assert main([str(tmp_path / "nowhere")]) == 2
    assert main([str(tmp_path / "run")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [f"domain_gap: {tmp_path / 'nowhere'}: no such run folder",
                     f"domain_gap: {tmp_path / 'run'}: no telemetry.csv "
                     "(a run folder holds frames.npz and telemetry.csv)"]


def test_domain_gap_of_a_recorded_run_is_the_cars_ball(real_runs):
    """leftTurnKalman: the real runs' ranges (ball 120-150, 145-175, 11-16; image mean 88-118), and the
    report's `paper` mask reading 15-20 % long on the real ball (the car's own mask reads its range)."""
    from calibration.runs.domain_gap import run_stats

    stats = run_stats(real_runs / "leftTurnKalman")
    r, g, b = stats.ball_rgb
    assert 120 <= r <= 150 and 145 <= g <= 175 and 11 <= b <= 16
    assert 88 <= stats.image_mean <= 118
    assert 1.15 <= stats.paper_range_ratio <= 1.20
    assert 0.98 <= stats.flown_range_ratio <= 1.05 and 1.10 <= stats.disc_range_ratio <= 1.22  # 1.022, 1.205
    assert stats.ball_green_slope == pytest.approx(0.114, abs=0.001)  # the car's own mask: 0.120
