"""cli/run.py: bad input to `twin motion-fit`, `twin camera-fit` and `twin calibrate` ends in one
line on stderr that names the file and the problem, and exit code 2; never a traceback.

Each bad input is a good one, built here and accepted by the same command (the fixtures check),
broken in one way. ``capfd`` rather than ``capsys``: it also catches what OpenCV writes to the
process's stderr.
"""
import csv
import shutil
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from calibration.fit.measurements import DEFAULT_MEASUREMENTS
from cli import EXIT_USAGE, main
from controller.telemetry import read_telemetry
from tests.cli_support import write_follower_log

BROKEN_LINE = 6
"""The telemetry line (header = 1) the edits break."""


def _one_error_line(capfd: pytest.CaptureFixture, argv: list[str]) -> str:
    code = main(argv)
    err = capfd.readouterr().err
    assert code == EXIT_USAGE, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err.strip()


# ---------------------------------------------------------------- motion-fit

@pytest.fixture(scope="module")
def follower_log(tmp_path_factory) -> Path:
    """A telemetry.csv the way `follower-car run` writes it: the real Follower, the ball hidden every 7th frame."""
    path = tmp_path_factory.mktemp("run") / "telemetry.csv"
    write_follower_log(path, frames=40, hidden_every=7, column_px=lambda i: 20 + 5 * i % 40)
    assert read_telemetry(path)["coasting"].any()  # coasting frames log finite rates: the log fits
    assert main(["motion-fit", str(path)]) == 0
    return path


def _set_cell(column: str, value: str) -> Callable[[list[list[str]]], None]:
    def edit(rows: list[list[str]]) -> None:
        rows[BROKEN_LINE - 1][rows[0].index(column)] = value
    return edit


def _drop_column(column: str) -> Callable[[list[list[str]]], None]:
    def edit(rows: list[list[str]]) -> None:
        j = rows[0].index(column)
        rows[:] = [row[:j] + row[j + 1:] for row in rows]
    return edit


def _cut_row(rows: list[list[str]]) -> None:
    rows[BROKEN_LINE - 1] = rows[BROKEN_LINE - 1][:3]


def _header_only(rows: list[list[str]]) -> None:
    del rows[1:]


@pytest.mark.parametrize("edit,phrase", [
    (_drop_column("kf_angle_rate"), "missing column(s) kf_angle_rate; motion-fit needs telemetry written by "
                                    "this project's follower (`twin run` or `follower-car run`)"),
    (_set_cell("kf_angle_rate", "fast"), f":{BROKEN_LINE}: column 'kf_angle_rate': 'fast' is not a number"),
    (_set_cell("kf_range_rate", "nan"), f"line {BROKEN_LINE}: kf_range_rate is 'nan', expected a finite number"),
    (_set_cell("duty_right", "nan"), f"line {BROKEN_LINE}: duty_right is 'nan', expected a finite number"),
    (_cut_row, f":{BROKEN_LINE}: 3 cells"),
    (_header_only, "0 frame(s) with the ball visible and a duty at or above the dead band"),
], ids=["missing-column", "text-rate", "nan-rate", "nan-duty", "ragged-row", "no-rows"])
def test_motion_fit_refuses_a_broken_log(follower_log, tmp_path, capfd, edit, phrase):
    rows = list(csv.reader(follower_log.open(newline="")))
    edit(rows)
    bad = tmp_path / "telemetry.csv"
    with bad.open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    line = _one_error_line(capfd, ["motion-fit", str(bad)])
    assert line.startswith(f"twin: {bad}") and phrase in line


def test_motion_fit_refuses_a_log_that_is_not_utf8(follower_log, tmp_path, capfd):
    bad = tmp_path / "telemetry.csv"
    bad.write_bytes(follower_log.read_bytes().replace(b"t_s", b"t_\xe9s", 1))
    assert _one_error_line(capfd, ["motion-fit", str(bad)]) == (
        f"twin: {bad}: not UTF-8 text (invalid continuation byte at byte 2), expected a telemetry CSV")


def test_motion_fit_refuses_the_2019_cars_log(real_runs, capfd):
    path = real_runs / "leftTurnKalman" / "telemetry.csv"
    line = _one_error_line(capfd, ["motion-fit", str(path)])
    assert line.startswith(f"twin: {path}: missing column(s) visible, duty_left, duty_right, kf_range_rate, "
                           "kf_angle_rate; motion-fit needs telemetry written by this project's follower")


# ---------------------------------------------------------------- camera-fit

@pytest.fixture(scope="module")
def photos(tmp_path_factory) -> Path:
    """Five PNGs of a yellow disk at different columns and sizes, with their labels.csv."""
    cv2 = pytest.importorskip("cv2")
    folder = tmp_path_factory.mktemp("photos")
    lines = ["file,range_m,angle_deg"]
    for i, x_px in enumerate([12, 25, 40, 52, 66]):
        frame = np.full((240, 320, 3), 70, np.uint8)
        cv2.circle(frame, (4 * x_px, 120), 6 + i, (0, 255, 255), -1)  # BGR yellow
        cv2.imwrite(str(folder / f"{i}.png"), frame)
        lines.append(f"{i}.png,{0.5 + 0.1 * i},{10.0 * i - 20}")
    (folder / "labels.csv").write_text("\n".join(lines) + "\n")
    assert main(["camera-fit", str(folder)]) == 0
    return folder


def _append_to_labels(data: bytes) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        with (folder / "labels.csv").open("ab") as f:
            f.write(data)
    return edit


def _blank_images(folder: Path) -> None:
    import cv2

    for image in folder.glob("*.png"):
        cv2.imwrite(str(image), np.full((240, 320, 3), 70, np.uint8))


@pytest.mark.parametrize("edit,named,phrase", [
    (_append_to_labels(b"a.png,1\n"), "labels.csv",
     "labels.csv line 7: 2 cell(s), expected 3 (file, range_m, angle_deg)"),
    (_append_to_labels(b"0.png,0.5,\xe9\n"), "labels.csv",
     "labels.csv: not UTF-8 text; expected a CSV with columns file, range_m, angle_deg"),
    (lambda folder: (folder / "2.png").unlink(), "2.png", "2.png: no such image (listed in labels.csv)"),
    (_blank_images, "", ": the ball was not detected in 5 of 5 images (0.png, 1.png, 2.png, ...)"),
    (shutil.rmtree, "", ": no such folder"),
], ids=["short-row", "not-utf8", "missing-image", "no-ball", "no-folder"])
def test_camera_fit_refuses_a_broken_folder(photos, tmp_path, capfd, edit, named, phrase):
    folder = shutil.copytree(photos, tmp_path / "photos")
    edit(folder)
    line = _one_error_line(capfd, ["camera-fit", str(folder)])
    assert line.startswith(f"twin: {folder / named}") and phrase in line


# ---------------------------------------------------------------- calibrate --measurements

@pytest.mark.parametrize("old,new,phrase", [
    ("s_d = 5.0", "s_d = -1.0", "speed_decay.s_d: must be in [0, 100], got -1.0"),
    ("theta0_deg = 15.0", "theta0_deg = 200.0", "straight_correction.theta0_deg: must be in [-90, 90], got 200.0"),
], ids=["negative-s_d", "theta0-200"])
def test_calibrate_refuses_a_measurement_out_of_range(tmp_path, capfd, old, new, phrase):
    text = DEFAULT_MEASUREMENTS.read_text()
    assert old in text
    bad = tmp_path / "my_car.toml"
    bad.write_text(text.replace(old, new))
    assert _one_error_line(capfd, ["calibrate", "--measurements", str(bad), "--quiet"]) == f"twin: {bad}: {phrase}"


def test_calibrate_refuses_a_directory_as_measurements(tmp_path, capfd):
    line = _one_error_line(capfd, ["calibrate", "--measurements", str(tmp_path), "--quiet"])
    assert line == f"twin: {tmp_path}: is a directory, expected a TOML file"


def test_params_that_are_a_directory_are_refused_by_name(tmp_path, capfd):
    line = _one_error_line(capfd, ["drive", "--duty-left", "1", "--duty-right", "1", "--params", str(tmp_path)])
    assert line == f"twin: {tmp_path}: is a directory, expected a TOML file"


def test_a_twin_table_that_makes_the_simulation_diverge_is_named(tmp_path, capfd):
    bad = tmp_path / "params.toml"
    # every value within its bound, but a 100 V supply into 1 micro-ohm motors blows MuJoCo up
    bad.write_text("[twin]\nbattery_emf_v = 100.0\nbattery_resistance_ohm = 0.0\nmotor_resistance_ohm = 1e-6\n"
                   "motor_constant_left_v_s_per_rad = 1e-6\n")
    assert main(["drive", "--duty-left", "1", "--duty-right", "1", "--params", str(bad)]) == EXIT_USAGE
    err = capfd.readouterr().err
    assert "Traceback" not in err
    assert "twin: the simulation diverged (Physics state is invalid" in err and f"[twin] values of {bad}" in err


def test_drive_refuses_a_run_too_short_to_be_steady(capfd):
    line = _one_error_line(capfd, ["drive", "--duty-left", "1", "--duty-right", "1", "--duration", "0.5"])
    assert line == "twin: --duration: must be in [1, 10] s, got 0.5"


# ---------------------------------------------------------------- camera-fit on a recorded run

@pytest.fixture(scope="module")
def recorded(real_runs, tmp_path_factory) -> Path:
    """A run folder the car recorded, labelled by frame number, with a header typed with spaces."""
    folder = shutil.copytree(real_runs / "leftTurnKalman", tmp_path_factory.mktemp("rec") / "run")
    (folder / "labels.csv").write_text("file, range_m, angle_deg\n" + "".join(
        f"frames.npz#{i}, {r}, {a}\n" for i, r, a in ((0, 0.78, 3.5), (20, 0.57, -23.4), (30, 0.6, -10.0))))
    assert main(["camera-fit", str(folder)]) == 0
    return folder


def test_camera_fit_reads_a_spreadsheets_labels_with_a_bom(recorded, tmp_path, capfd):
    folder = shutil.copytree(recorded, tmp_path / "run")
    (folder / "labels.csv").write_bytes(b"\xef\xbb\xbf" + (recorded / "labels.csv").read_bytes())
    assert main(["camera-fit", str(folder)]) == 0, capfd.readouterr().err


@pytest.mark.parametrize("label,named,phrase", [
    ("frames.npz#abc", "frames.npz#abc", "no such frame (the run has frames 0-90)"),
    ("frames.npz#\u00b2", "frames.npz#\u00b2", "no such frame (the run has frames 0-90)"),
    ("frames.npz#-1", "frames.npz#-1", "no such frame (the run has frames 0-90)"),
    ("frames.npz#91", "frames.npz#91", "no such frame (the run has frames 0-90)"),
], ids=["text", "superscript", "negative", "past-the-end"])
def test_camera_fit_refuses_a_frame_the_run_does_not_have(recorded, tmp_path, capfd, label, named, phrase):
    folder = shutil.copytree(recorded, tmp_path / "run")
    with (folder / "labels.csv").open("a", encoding="utf-8") as f:
        f.write(f"{label}, 1.0, 0.0\n")
    line = _one_error_line(capfd, ["camera-fit", str(folder)])
    assert line == f"twin: {folder / named}: {phrase}"


def test_camera_fit_refuses_a_truncated_frames_npz(recorded, tmp_path, capfd):
    folder = shutil.copytree(recorded, tmp_path / "run")
    npz = folder / "frames.npz"
    npz.write_bytes(npz.read_bytes()[:2000])
    line = _one_error_line(capfd, ["camera-fit", str(folder)])
    assert line.startswith(f"twin: {npz}: unreadable")


def test_camera_fit_names_the_folder_when_one_frame_is_labelled(recorded, tmp_path, capfd):
    folder = shutil.copytree(recorded, tmp_path / "run")
    (folder / "labels.csv").write_text("file,range_m,angle_deg\nframes.npz#0,0.78,3.5\n")
    line = _one_error_line(capfd, ["camera-fit", str(folder)])
    assert line == f"twin: {folder}: need the ball at two or more different image columns to fit Eq. 13"
