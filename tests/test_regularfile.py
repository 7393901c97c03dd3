"""controller/regularfile.py: the one safe open, for params files (links followed) and run folders (not)."""
import os

import pytest

from controller.car.recorder import assemble_frames
from controller.params import load_params
from controller.regularfile import open_regular

RUN_FOLDER = {"what": "run folder", "expected": "a regular file", "follow_symlinks": False}


def _refused(path, **options) -> str:
    with pytest.raises(ValueError) as err:
        os.close(open_regular(path, **{"what": "params", "expected": "a TOML file", **options}))
    message = str(err.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message


def test_a_regular_file_opens_and_a_link_to_it_only_when_links_are_followed(tmp_path):
    target = tmp_path / "p.toml"
    target.write_text("x = 1\n")
    link = tmp_path / "link.toml"
    link.symlink_to(target)
    for path in (target, link):
        with os.fdopen(open_regular(path, what="params", expected="a TOML file"), "rb") as f:
            assert f.read() == b"x = 1\n"
    assert _refused(link, **RUN_FOLDER) == f"{link}: a symlink, expected a regular file; refusing to follow it"
    with os.fdopen(open_regular(target, **RUN_FOLDER), "rb") as f:
        assert f.read() == b"x = 1\n"


def test_missing_files_and_folders_are_named(tmp_path):
    """(A FIFO is refused without blocking: tests/test_tomlfile.py, through the same open.)"""
    assert _refused(tmp_path / "none.toml") == f"{tmp_path / 'none.toml'}: no such params file"
    assert _refused(tmp_path) == f"{tmp_path}: is a directory, expected a TOML file"
    assert _refused(tmp_path, flags=os.O_WRONLY, **RUN_FOLDER) == f"{tmp_path}: is a directory, expected a regular file"


def test_params_files_follow_links_and_run_folders_refuse_them(tmp_path):
    """The two users of the one open: a params file may be a link (a car's shared config), a run
    folder's telemetry may not (recovery truncates it)."""
    params = tmp_path / "real.toml"
    params.write_text("[steering]\nsteer_gain = 0.5\n")
    (tmp_path / "link.toml").symlink_to(params)
    assert load_params(tmp_path / "link.toml").steering.steer_gain == 0.5
    run = tmp_path / "run"
    run.mkdir()
    (run / "frames.u8").write_bytes(b"")
    (run / "frames.json").write_text('{"shape": [60, 80, 3]}')
    with pytest.raises(ValueError, match=r"telemetry\.csv: no such run folder file"):
        assemble_frames(run)
    elsewhere = tmp_path / "elsewhere.csv"
    elsewhere.write_text("t_s\n0.0\n")
    (run / "telemetry.csv").symlink_to(elsewhere)
    with pytest.raises(ValueError, match=r"telemetry\.csv: a symlink; a run folder holds only regular files"):
        assemble_frames(run)
    assert elsewhere.read_text() == "t_s\n0.0\n"   # recovery truncates the CSV: not through a link
