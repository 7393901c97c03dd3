"""The camera's pitch from floor seams' vanishing point, and the follower's fragments joined into one blob."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from calibration.overhead import detection as detect
from calibration.overhead import tracks as ov
from calibration.overhead import vanishing as vp

OVERHEAD_DATA = Path(__file__).resolve().parents[1] / "data" / "overhead"


def _seams_px(camera: ov.FloorCamera, yaw_deg: float, offsets_m: list[float], noise_px: float = 0.0,
              seed: int = 0) -> np.ndarray:
    """Floor lines at ``yaw_deg`` from the camera's forward axis, ``offsets_m`` apart across it, projected
    through ``camera`` between 1.0 and 3.0 m ahead, each end moved by up to ``noise_px``."""
    rng = np.random.default_rng(seed)
    along = np.array([math.sin(math.radians(yaw_deg)), math.cos(math.radians(yaw_deg)), 0.0])
    across = np.array([along[1], -along[0], 0.0])
    seams = []
    for offset_m in offsets_m:
        ends = np.array([offset_m * across + s * along for s in (1.0, 3.0)]) + np.array([0.0, 1.0, 0.0])
        seams.append(camera.project(ends) + rng.uniform(-noise_px, noise_px, (2, 2)))
    return np.array(seams)


@pytest.mark.parametrize("pitch_deg, yaw_deg", [(21.9, 0.0), (27.2, 12.0), (35.0, -25.0)])
def test_parallel_floor_lines_give_back_the_cameras_pitch(pitch_deg, yaw_deg):
    camera = ov.FloorCamera(focal_px=1030.0, height_m=0.95, pitch_deg=pitch_deg)
    seams = _seams_px(camera, yaw_deg, [-0.6, -0.35, -0.1, 0.15, 0.4, 0.65], noise_px=1.0)
    found = vp.pitch_from_seams(seams, camera.focal_px, camera.cy_px)
    assert found.pitch_deg == pytest.approx(pitch_deg, abs=0.1)
    assert found.vanishing_px[1] == pytest.approx(camera.horizon_v_px(), abs=5.0)
    assert 0.0 < found.pitch_sigma_deg < 0.3 and max(found.residual_px) < 1.5  # 1 px of label noise


def test_exact_seams_meet_on_the_horizon_and_the_pitch_moves_with_the_focal_length():
    camera = ov.FloorCamera(focal_px=1030.0, height_m=0.95, pitch_deg=24.0)
    seams = _seams_px(camera, 5.0, [-0.4, 0.0, 0.3])
    found = vp.pitch_from_seams(seams, 1030.0, camera.cy_px)
    assert found.pitch_deg == pytest.approx(24.0, abs=1e-6) and max(found.residual_px) < 1e-6
    rise = camera.cy_px - found.vanishing_px[1]
    assert vp.pitch_from_seams(seams, 1100.0, camera.cy_px).pitch_deg == pytest.approx(
        math.degrees(math.atan(rise / 1100.0)), abs=1e-6)


@pytest.mark.parametrize("seams, message", [
    ([[[100, 100], [120, 300]]], "expected at least 3"),
    ([[[100, 100], [120, 300]], [[700, 100], [680, 300]]], "expected at least 3"),
    ([[[100, 100], [120, 300]], [[400, 400], [405, 410]], [[700, 100], [680, 300]]], "seam 2: its ends are"),
    ([[[100, 100], [100, 300]], [[300, 100], [300, 300]], [[500, 100], [500, 300]]], "parallel in the image"),
    ([[[100, 100], [120, 300]], [[600, 100], [580, 300]], [[350, 100], [350, 300]]],
     "not floor lines seen from above"),  # meet below
    ([[100, 100, 120, 300]], "expected a list of seams"),
])
def test_bad_seam_labels_are_one_line(seams, message):
    with pytest.raises(ValueError, match=message) as err:
        vp.pitch_from_seams(seams, 1030.0, 360.0)
    assert "\n" not in str(err.value)


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    path = tmp_path / "edited.toml"
    text = (OVERHEAD_DATA / "sporadicObscurationNoKalman.toml").read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def test_a_pitch_the_seams_do_not_give_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="the \\[\\[seam\\]\\] labels give 27.1"):
        ov.load_calibration(_edited(tmp_path, "pitch_deg = 27.177", "pitch_deg = 21.869"))
    with pytest.raises(ValueError, match="unknown key seam.c_px"):
        ov.load_calibration(_edited(tmp_path, "a_px = [390, 280]", "c_px = [390, 280]"))
    with pytest.raises(ValueError, match="seam: missing key 'b_px'"):
        ov.load_calibration(_edited(tmp_path, "b_px = [312, 373]", ""))


@pytest.mark.parametrize("run", ["leftTurnKalman", "sporadicObscurationNoKalman"])
def test_shipped_cameras_take_the_floorboards_pitch_and_the_lengths_height(run):
    """The pitch is the seams' (within 0.01 deg: the file's rounding) and the height the [[length]]s' at it."""
    calibration = ov.load_calibration(OVERHEAD_DATA / f"{run}.toml")
    assert calibration.seam_pitch is not None
    assert calibration.camera.pitch_deg == pytest.approx(calibration.seam_pitch.pitch_deg, abs=0.01)
    assert calibration.camera.height_m == pytest.approx(ov.height_for_lengths(calibration.camera,
                                                                              calibration.lengths), abs=0.001)


def _car_mask(camera: ov.FloorCamera, centre_m: tuple[float, float], gap_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """A 25 x 17 cm car's outline on the chassis plane through ``camera`` as foreground, with ``gap_rows`` rows
    across its middle left out (a dark band that matches the floor); its true centre in pixels."""
    x, y = centre_m
    corners = np.array([[x - 0.085, y - 0.125], [x + 0.085, y - 0.125], [x + 0.085, y + 0.125], [x - 0.085, y + 0.125]])
    z = ov.FOLLOWER_POINT_HEIGHT_M
    outline = camera.project(np.column_stack([corners, np.full(4, z)]))
    mask = np.zeros((ov.IMAGE_SIZE_PX[1], ov.IMAGE_SIZE_PX[0]), np.uint8)
    cv2.fillPoly(mask, [np.round(outline).astype(np.int32)], 1)
    centre_px = camera.project(np.array([[x, y, z]]))[0]
    row = int(round(centre_px[1]))
    mask[row - gap_rows // 2:row + gap_rows - gap_rows // 2] = 0
    return mask > 0, centre_px


def test_a_car_split_in_two_is_taken_whole_by_the_follower_track():
    camera = ov.FloorCamera(focal_px=1030.0, height_m=0.95, pitch_deg=21.9)
    mask, centre_px = _car_mask(camera, (0.1, 1.4), gap_rows=16)
    (full,) = detect.foreground_blobs(_car_mask(camera, (0.1, 1.4), gap_rows=0)[0])  # the car seen whole
    assert math.hypot(full.u_px - centre_px[0], full.v_px - centre_px[1]) < 8.0  # its nearer half looks bigger
    speck = np.zeros_like(mask)
    far_u, far_v = camera.project(np.array([[0.9, 1.4, 0.04]]))[0].astype(int)
    speck[far_v - 10:far_v + 10, far_u - 10:far_u + 10] = True  # another moving thing, 0.8 m away
    blobs = detect.foreground_blobs(mask | speck)
    assert len(blobs) == 3
    alone = detect.Tracker((centre_px[0], centre_px[1] + 40.0), 40.0).update(blobs)  # nearest: the rear half
    assert alone is not None and abs(alone.v_px - centre_px[1]) > 20.0
    track = detect.Tracker((centre_px[0], centre_px[1] + 40.0), 40.0)
    whole = track.update(blobs, merge=lambda taken: ov.follower_union(blobs, taken, camera))
    assert whole is not None and math.hypot(whole.u_px - full.u_px, whole.v_px - full.v_px) < 2.0
    assert track.position == pytest.approx([whole.u_px, whole.v_px])  # the next prediction starts from the whole
    assert whole.size_px ** 2 == pytest.approx(sum(b.size_px ** 2 for b in blobs if b.u_px < far_u - 50), rel=1e-9)


def test_union_pools_the_fragments_areas():
    parts = [detect.Blob(100.0, 200.0, 30.0, 215.0, 0.45), detect.Blob(100.0, 260.0, 40.0, 280.0, 0.8)]
    whole = detect.union(parts)
    assert (whole.u_px, whole.v_px) == pytest.approx((100.0, (200 * 900 + 260 * 1600) / 2500))
    assert whole.size_px == pytest.approx(50.0) and whole.bottom_px == 280.0 and whole.confidence == 1.0
    with pytest.raises(ValueError, match="union of no blobs"):
        detect.union([])


def test_the_truck_box_stands_at_the_balls_coast_while_it_is_lost():
    ball = detect.Tracker((500.0, 300.0), 40.0, size_px=40.0)
    ball.update([detect.Blob(510.0, 302.0, 40.0, 322.0, 0.9)])
    assert ball.update([]) is None  # lost this frame
    coast = ball.estimate()
    assert coast is not None and coast.u_px > 510.0 and coast.size_px == pytest.approx(40.0)
    beside = detect.Blob(coast.u_px + 30.0, coast.v_px + 80.0, 60.0, 420.0, 1.0)
    assert ov._in_truck_box(beside, coast) and not ov._in_truck_box(beside, None)
    assert detect.Tracker((0.0, 0.0), 40.0).estimate() is None  # no size: no box


def test_a_fragment_too_small_to_place_the_car_is_not_taken():
    camera = ov.FloorCamera(focal_px=1030.0, height_m=0.95, pitch_deg=21.9)
    u, v = camera.project(np.array([[0.1, 2.4, ov.FOLLOWER_POINT_HEIGHT_M]]))[0]
    footprint = ov.footprint_px(camera, u, v)
    side = math.sqrt(footprint)  # what the car's top fills there, seen whole
    assert 1000.0 < footprint < 3000.0  # 4.25 dm^2 at 2.4 m, seen at 20 deg: about 1900 px
    for share, taken in ((0.15, False), (0.6, True)):
        half = int(round(side * math.sqrt(share) / 2))
        mask = np.zeros((ov.IMAGE_SIZE_PX[1], ov.IMAGE_SIZE_PX[0]), bool)
        mask[int(v) - half:int(v) + half, int(u) - half:int(u) + half] = True
        blobs = detect.foreground_blobs(mask)
        track = detect.Tracker((u, v), 40.0)
        got = track.update(blobs, merge=lambda best, blobs=blobs: ov.follower_union(blobs, best, camera))
        assert (got is not None) == taken and track.missed == (0 if taken else 1)
