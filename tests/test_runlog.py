"""controller/runlog.py: the run-folder format, malformed folders refused with one clear line, frames streamed."""
import io
import shutil
import zipfile

import numpy as np
import pytest

from cli.replay import main as replay_main
from controller.runfolder import part_path
from controller.runlog import MAX_FRAME_SIDE_PX, load_run, write_frames

N = 91
"""Rows of leftTurnKalman."""


@pytest.fixture(scope="module")
def recorded(real_runs):
    with np.load(real_runs / "leftTurnKalman" / "frames.npz") as npz:
        return {name: npz[name] for name in npz.files}


@pytest.fixture
def folder(real_runs, tmp_path):
    """leftTurnKalman's telemetry in a fresh folder, without frames."""
    shutil.copy(real_runs / "leftTurnKalman" / "telemetry.csv", tmp_path / "telemetry.csv")
    return tmp_path


def _refused(folder, capsys) -> str:
    """The one line ``controller.replay`` prints for the folder (exit 2), which ``load_run`` raises too."""
    with pytest.raises(ValueError) as err:
        load_run(folder)
    assert replay_main([str(folder)]) == 2
    printed = capsys.readouterr().err
    assert printed == f"replay: {err.value}\n" and "Traceback" not in printed
    return str(err.value)


def test_the_shipped_2019_runs_stream_the_same_frames_as_numpy_loads(real_runs, recorded):
    run = load_run(real_runs / "leftTurnKalman")
    assert run.camera.shape == (N, 60, 80, 3) and run.mask.shape == (N, 60, 80) and run.frame_shape == (60, 80)
    assert all(np.array_equal(frame, recorded["camera"][i]) for i, frame in enumerate(run.camera))
    assert np.array_equal(run.mask[40], recorded["mask"][40])
    assert np.array_equal(run.camera[10], recorded["camera"][10])  # going back reopens the member
    assert np.array_equal(run.camera[85:], recorded["camera"][85:]) and np.array_equal(run.mask, recorded["mask"])


def test_written_frames_read_back_exactly(folder, recorded):
    write_frames(folder / "frames.npz", recorded["camera"], recorded["frame"], recorded["mask"])
    with zipfile.ZipFile(folder / "frames.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}
    run = load_run(folder)
    assert np.array_equal(run.camera, recorded["camera"]) and np.array_equal(run.mask, recorded["mask"])
    assert not (folder / "frames.part.npz").exists()


def test_frames_are_written_under_the_run_folders_one_temporary_name(folder, recorded, tmp_path):
    """``controller.runfolder.part_path`` names every temporary file (``frames.part.npz``): a leftover of an
    interrupted write is replaced, a link planted under that name is refused and its target kept."""
    assert part_path(folder / "frames.npz") == folder / "frames.part.npz"
    (folder / "frames.part.npz").write_bytes(b"half a zip")
    write_frames(folder / "frames.npz", recorded["camera"][:3], recorded["frame"][:3])
    assert not (folder / "frames.part.npz").exists()
    with np.load(folder / "frames.npz") as npz:
        assert np.array_equal(npz["camera"], recorded["camera"][:3])
    victim = tmp_path.parent / f"{tmp_path.name}-victim.txt"
    victim.write_text("precious\n")
    (folder / "frames.part.npz").symlink_to(victim)
    with pytest.raises(ValueError, match=r"frames\.part\.npz: not a regular file; refusing to write over it"):
        write_frames(folder / "frames.npz", recorded["camera"][:3], recorded["frame"][:3])
    assert victim.read_text() == "precious\n"


def _npz(folder, **arrays):
    base = {"camera": None, "mask": None}
    np.savez_compressed(folder / "frames.npz", **{k: v for k, v in {**base, **arrays}.items() if v is not None})
    return folder / "frames.npz"


@pytest.mark.parametrize("mask,got", [
    (lambda m: m[:-1], "got (90, 60, 80) bool"),                                       # zip() truncated it
    (lambda m: m.reshape(N, -1)[:, 0], "got (91,) bool"),                              # 1-D
    (lambda m: np.where(m, np.nan, 0.0), "got (91, 60, 80) float64"),                  # NaN floats: IoU 0
    (lambda m: m[:, :, :79], "got (91, 60, 79) bool"),                                 # a traceback before
    (lambda m: m[:, :59], "got (91, 59, 80) bool"),
])
def test_masks_that_do_not_fit_the_camera_are_refused(folder, recorded, capsys, mask, got):
    npz = _npz(folder, camera=recorded["camera"], mask=mask(recorded["mask"]))
    assert _refused(folder, capsys) == (f"{npz}: 'mask' must be (N, H, W) = (91, 60, 80) bool like the camera, "
                                        + got)


def test_a_camera_of_the_wrong_length_or_shape_is_refused(folder, recorded, capsys):
    npz = _npz(folder, camera=recorded["camera"][:90])
    assert _refused(folder, capsys) == f"{npz}: 90 frames but 91 telemetry rows"
    _npz(folder, camera=recorded["camera"][..., 0])
    assert "'camera' must be (N, H, W, 3) uint8" in _refused(folder, capsys)
    _npz(folder, camera=np.zeros((N, 1, MAX_FRAME_SIDE_PX + 1, 3), np.uint8))
    assert f"1 <= H, W <= {MAX_FRAME_SIDE_PX}, got (91, 1, 4097, 3) uint8" in _refused(folder, capsys)


def _npy_header(shape, descr="|u1") -> bytes:
    f = io.BytesIO()
    np.lib.format.write_array_header_1_0(f, {"descr": descr, "fortran_order": False, "shape": shape})
    return f.getvalue()


def test_a_header_claiming_13_tib_is_refused_before_anything_is_allocated(folder, capsys):
    shape = (N, 240_000, 220_000, 3)   # 13.2 TiB of uint8
    with zipfile.ZipFile(folder / "frames.npz", "w") as z:
        z.writestr("camera.npy", _npy_header(shape))
    npz = folder / "frames.npz"
    assert npz.stat().st_size < 400
    assert _refused(folder, capsys) == (f"{npz}: 'camera': header claims shape {shape} uint8 "
                                        f"({N * 240_000 * 220_000 * 3} bytes) but the member holds 0 bytes")


def test_pickled_objects_and_non_arrays_are_refused(folder, capsys):
    np.savez(folder / "frames.npz", camera=np.array([{"a": 1}] * N, dtype=object))
    assert "'camera': expected a C-ordered numeric array, got object" in _refused(folder, capsys)
    with zipfile.ZipFile(folder / "frames.npz", "w") as z:
        z.writestr("camera.npy", b"not an array at all")
    assert "'camera': not a .npy array" in _refused(folder, capsys)
    (folder / "frames.npz").write_bytes(b"PK\x03\x04 cut short")
    assert _refused(folder, capsys).startswith(f"{folder / 'frames.npz'}: unreadable")


def test_corrupt_frame_data_is_named_when_the_frame_is_read(folder, recorded, capsys):
    npz = _npz(folder, camera=recorded["camera"], mask=recorded["mask"])
    data = bytearray(npz.read_bytes())
    with zipfile.ZipFile(npz) as z:
        info = z.getinfo("camera.npy")
    middle = info.header_offset + 30 + len(info.filename) + info.compress_size // 2
    data[middle:middle + 64] = bytes(64)   # the directory is intact, the compressed frames are not
    npz.write_bytes(bytes(data))
    run = load_run(folder)   # headers are fine
    with pytest.raises(ValueError, match=rf"^{npz}: camera.npy: unreadable"):
        for _ in run.camera:
            pass
    assert replay_main([str(folder)]) == 2
    assert capsys.readouterr().err.startswith(f"replay: {npz}: camera.npy: unreadable")


def test_a_missing_folder_is_named(tmp_path, capsys):
    assert _refused(tmp_path / "nowhere", capsys) == f"{tmp_path / 'nowhere'}: no such run folder"
