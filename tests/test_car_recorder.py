"""controller/car/recorder.py: run folders, and frames that survive a crash."""
import time

import numpy as np
import pytest

from controller.car.recorder import RunRecorder, assemble_frames, new_run_dir
from controller.follower import Follower
from controller.params import preset
from controller.replay import replay
from controller.runlog import load_run
from controller.telemetry import read_telemetry


def test_run_folders_expand_strftime_and_never_overwrite(tmp_path):
    now = time.strptime("2019-05-01 14:03:09", "%Y-%m-%d %H:%M:%S")
    first = new_run_dir(tmp_path / "runs" / "%Y%m%d-%H%M%S", now)
    assert first == tmp_path / "runs" / "20190501-140309" and first.is_dir()
    assert new_run_dir(tmp_path / "runs" / "%Y%m%d-%H%M%S", now) == first  # still empty: reused
    (first / "telemetry.csv").write_text("t_s\n")
    assert new_run_dir(tmp_path / "runs" / "%Y%m%d-%H%M%S", now).name == "20190501-140309-2"


def record(run, out, n, *, close):
    follower = Follower(preset("flown2019"))
    recorder = RunRecorder(out, save_frames=True)
    for i in range(n):
        recorder.write(run.camera[i], follower.step(run.camera[i], float(run.log["t_s"][i])).record)
    if close:
        recorder.close()
    return recorder


def test_a_closed_recording_is_a_run_folder_that_replays_to_itself(real_runs, tmp_path):
    run = load_run(real_runs / "leftTurnKalman")
    record(run, tmp_path, 30, close=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames.npz", "telemetry.csv"]
    rec = load_run(tmp_path)
    assert np.array_equal(rec.camera, run.camera[:30])
    replayed = replay(rec, preset("flown2019")).replayed
    assert np.array_equal(replayed["duty_left"], rec.log["duty_left"])
    assert np.array_equal(replayed["duty_right"], rec.log["duty_right"])


def test_after_a_crash_the_frames_on_disk_are_recovered_aligned_with_the_rows(real_runs, tmp_path):
    run = load_run(real_runs / "leftTurnKalman")
    recorder = record(run, tmp_path, 25, close=False)
    # The crash: frame 25 was half written, and its row not at all; a row cut short is possible too.
    recorder._raw.write(run.camera[25].tobytes()[:5000])
    recorder._raw.flush()
    with open(tmp_path / "telemetry.csv", "a") as f:
        f.write("2.31,25,1,40.5")
    assert assemble_frames(tmp_path) == 25
    rec = load_run(tmp_path)
    assert rec.n_frames == 25 and np.array_equal(rec.camera, run.camera[:25])
    assert list(np.load(tmp_path / "frames.npz")["frame"]) == list(read_telemetry(tmp_path / "telemetry.csv")["frame"])
    text = (tmp_path / "telemetry.csv").read_text()
    assert text.endswith("\n") and "2.31,25,1,40.5" not in text  # the line cut short is gone
    assert not (tmp_path / "frames.u8").exists()


def test_a_frame_written_before_its_row_is_not_an_extra_frame(real_runs, tmp_path):
    run = load_run(real_runs / "leftTurnKalman")
    recorder = record(run, tmp_path, 10, close=False)
    recorder._raw.write(run.camera[10].tobytes())  # the whole frame, then the crash before its row
    recorder._raw.flush()
    assert assemble_frames(tmp_path) == 10
    assert load_run(tmp_path).n_frames == 10


def test_assembling_a_folder_without_raw_frames_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="no frames.u8"):
        assemble_frames(tmp_path)


# ---------------------------------------------------------------- recover never destroys data

def _crashed(real_runs, folder, n=12):
    """A drive of ``n`` frames that crashed before ``close``: frames.u8, frames.json and telemetry.csv."""
    run = load_run(real_runs / "leftTurnKalman")
    recorder = record(run, folder, n, close=False)
    recorder._raw.flush()
    return run


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file() and not p.is_symlink()}


def test_recover_without_frames_json_keeps_the_raw_frames(real_runs, tmp_path):
    _crashed(real_runs, tmp_path)
    (tmp_path / "frames.json").unlink()
    before = _snapshot(tmp_path)
    with pytest.raises(ValueError) as err:
        assemble_frames(tmp_path)
    assert str(err.value) == (f"{tmp_path / 'frames.u8'}: holds {12 * 60 * 80 * 3} bytes but frames.json (the "
                              "frames' shape) is missing, so they cannot be cut into frames; the files are left "
                              "as they are")
    assert _snapshot(tmp_path) == before and not (tmp_path / "frames.npz").exists()


@pytest.mark.parametrize("shape_json", ['{"shape": [0, 80, 3]}', '{"shape": [60, 80]}', '{"shape": "60x80"}',
                                        '{"shape": [60, 80.5, 3]}', "[60, 80, 3]", "{", ""])
def test_recover_with_a_broken_frames_json_names_it_and_keeps_everything(real_runs, tmp_path, shape_json):
    _crashed(real_runs, tmp_path)
    (tmp_path / "frames.json").write_text(shape_json)
    before = _snapshot(tmp_path)
    with pytest.raises(ValueError, match=rf"^{tmp_path / 'frames.json'}: "):
        assemble_frames(tmp_path)
    assert _snapshot(tmp_path) == before


def test_recover_does_not_follow_a_planted_part_link(real_runs, tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    _crashed(real_runs, folder)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (folder / "frames.part.npz").symlink_to(victim)  # controller.runfolder.part_path's name
    with pytest.raises(ValueError, match=r"frames\.part\.npz: a symlink; a run folder holds only regular files"):
        assemble_frames(folder)
    assert victim.read_text() == "precious\n" and (folder / "frames.u8").stat().st_size == 12 * 60 * 80 * 3


def test_recover_does_not_truncate_a_linked_telemetry_file(real_runs, tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    _crashed(real_runs, folder)
    victim = tmp_path / "victim.csv"
    victim.write_text((folder / "telemetry.csv").read_text() + "a last line without its newline")
    (folder / "telemetry.csv").unlink()
    (folder / "telemetry.csv").symlink_to(victim)
    before = victim.read_text()
    with pytest.raises(ValueError, match=r"telemetry\.csv: a symlink"):
        assemble_frames(folder)
    assert victim.read_text() == before and (folder / "frames.u8").exists()


def test_recover_refuses_a_fifo_without_blocking(real_runs, tmp_path):
    import os

    _crashed(real_runs, tmp_path)
    (tmp_path / "frames.json").unlink()
    os.mkfifo(tmp_path / "frames.json")
    with pytest.raises(ValueError, match=r"frames\.json: not a regular file"):
        assemble_frames(tmp_path)
    assert (tmp_path / "frames.u8").exists()


def test_recover_command_says_what_is_wrong_in_one_line(real_runs, tmp_path, caplog):
    from cli.car import main

    _crashed(real_runs, tmp_path)
    (tmp_path / "frames.json").unlink()
    assert main(["recover", str(tmp_path)]) == 2
    [line] = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
    assert line.startswith(f"follower-car: {tmp_path / 'frames.u8'}: holds ") and "\n" not in line
    assert (tmp_path / "frames.u8").stat().st_size > 0 and not (tmp_path / "frames.npz").exists()


def test_a_recording_keeps_the_params_it_was_driven_with(real_runs, tmp_path):
    from controller.params import load_params

    run = load_run(real_runs / "leftTurnKalman")
    params = preset("flown2019")
    recorder = RunRecorder(tmp_path, save_frames=False, params=params)
    recorder.write(run.camera[0], Follower(params).step(run.camera[0], 0.0).record)
    recorder.close()
    assert load_params(tmp_path / "params.toml") == params
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.toml", "telemetry.csv"]


def test_a_recording_replays_to_itself_with_its_own_params(real_runs, tmp_path, capsys):
    from cli.replay import main

    run = load_run(real_runs / "leftTurnKalman")
    follower = Follower(preset("paper"), kalman=False)   # neither replay's default preset nor its filter
    recorder = RunRecorder(tmp_path, save_frames=True, params=follower.params)
    for i in range(30):
        recorder.write(run.camera[i], follower.step(run.camera[i], float(run.log["t_s"][i])).record)
    recorder.close()
    assert main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"params: {tmp_path / 'params.toml'} (recorded with the run)" in out and "filter off" in out
    duty_rows = [line.split() for line in out.splitlines() if line.startswith("duty_")]
    assert [(row[0], float(row[2])) for row in duty_rows] == [("duty_left", 0.0), ("duty_right", 0.0)]
