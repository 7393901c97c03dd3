"""calibration/fit/ball_renders.py and camera_fit.py: Eq. 13-14 fitted to rendered twin images of known truth."""
import dataclasses
import math

import numpy as np
import pytest

from calibration.fit.ball_renders import ANGLES_DEG, RANGES_M, BallRenders
from calibration.fit.camera_fit import fit_camera_folder, fit_labelled, read_labels, write_labelled
from controller.params import preset

PERCEPTION = preset("paper").perception


@pytest.fixture(scope="module")
def frames():
    with BallRenders("yellow") as renders:
        return renders.labelled()


def test_labels_are_the_true_range_and_azimuth(frames):
    assert len(frames) == len(RANGES_M) * len(ANGLES_DEG)
    wanted = [(r, a) for r in RANGES_M for a in ANGLES_DEG]
    for (_, frame, range_m, angle_deg), (r, a) in zip(frames, wanted):
        assert frame.shape == (60, 80, 3) and frame.dtype == np.uint8
        assert range_m == pytest.approx(r, abs=0.01)  # the ball's centre sits a little above the camera
        assert angle_deg == pytest.approx(a, abs=0.01)


def test_camera_fit_on_rendered_images_finds_the_twins_eq13(frames, tmp_path):
    """The twin's camera is built from Eq. 13 (0.495 deg per %, left edge -29.2 deg): the fit must find it."""
    folder = write_labelled(tmp_path / "renders", frames)
    assert [row[0] for row in read_labels(folder)] == [f[0] for f in frames]
    fit = fit_camera_folder(folder, PERCEPTION)
    assert fit.used == len(frames) and fit.skipped == ()
    assert fit.alpha_x_deg_per_pct == pytest.approx(0.495, abs=0.01)
    assert fit.beta0_deg == pytest.approx(-29.2, abs=0.5)
    assert fit.angle_rms_deg < 1.0  # a pixel is 0.62 deg; the peak pixel quantises
    predicted = [fit.range_const_m / math.sqrt(a) for a in _areas(frames)]
    truth = [f[2] for f in frames]
    assert np.sqrt(np.mean((np.array(predicted) / truth - 1.0) ** 2)) < 0.15  # Eq. 14 holds on the renders
    assert fit.range_const_m == pytest.approx(0.59, rel=0.10)  # the report's constant (Section V, Step 5)


def test_camera_fit_reads_the_frames_a_run_recorded(frames, tmp_path):
    """A run folder as `follower-car run --save-frames` leaves it, labelled by frame number."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    n = len(frames)
    np.savez(run_dir / "frames.npz", camera=np.stack([f[1] for f in frames]), frame=np.arange(n))
    (run_dir / "telemetry.csv").write_text("t_s,visible,duty_left,duty_right\n"
                                           + "".join(f"{0.1 * i},1,0.0,0.0\n" for i in range(n)))
    (run_dir / "labels.csv").write_text("file,range_m,angle_deg\n"
                                        + "".join(f"frames.npz#{i},{f[2]!r},{f[3]!r}\n" for i, f in enumerate(frames)))
    from_run = fit_camera_folder(run_dir, PERCEPTION)
    from_pngs = fit_camera_folder(write_labelled(tmp_path / "pngs", frames), PERCEPTION)
    assert from_run == from_pngs and from_run.used == n  # PNG is lossless: the same pixels, the same fit
    (run_dir / "labels.csv").write_text(f"file,range_m,angle_deg\nframes.npz#{n},1.0,0.0\n")
    with pytest.raises(ValueError, match=rf"frames\.npz#{n}: no such frame \(the run has frames 0-{n - 1}\)"):
        fit_camera_folder(run_dir, PERCEPTION)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_twins_range_constant_is_the_reports_whatever_the_sensor_noise(seed):
    with BallRenders("yellow", seed) as renders:
        fit = fit_labelled(renders.labelled(), PERCEPTION)
    # the calibration's target (table.RANGE_CONST_REL), at every seed
    assert fit.range_const_m == pytest.approx(0.59, rel=0.10)


def _areas(frames):
    from controller.perception import detect

    return [detect(f[1], PERCEPTION).area_pct for f in frames]


def test_the_balls_share_of_the_image_at_1_m():
    with BallRenders("green") as green:
        green_pct = green.area_pct(dataclasses.replace(PERCEPTION, color="green"))
    with BallRenders("yellow") as yellow:
        yellow_pct = yellow.area_pct(PERCEPTION)
        model = yellow.physics.model.ptr
        cam = model.camera("follower/onboard").id
        width_px, height_px = model.cam_resolution[cam]
        focal_px = model.cam_intrinsic[cam][0] / model.cam_sensorsize[cam][0] * width_px
        radius_m = model.geom("truck/ball_yellow").size[0]
    # The model's 7 cm ball at 1 m through the model's camera, as a full disk
    disk_pct = 100 * math.pi * (focal_px * math.tan(math.asin(radius_m / 1.0))) ** 2 / (width_px * height_px)
    assert disk_pct == pytest.approx(0.59, abs=0.01)  # what the report gives for the yellow ball at 1 m
    assert green_pct == pytest.approx(0.48, abs=0.05)  # Section III
    assert 0.3 < yellow_pct < disk_pct  # the 0.8 x peak threshold keeps the lit core, not the shaded rim
