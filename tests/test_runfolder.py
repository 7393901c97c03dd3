"""controller/runfolder.py: one writer at a time, whole files only, a mark while incomplete."""
import os

import pytest

from controller.runfolder import INCOMPLETE_MARKER, RunFolder, check_complete, part_path


def test_part_keeps_the_suffix_tools_read_the_format_from(tmp_path):
    assert part_path(tmp_path / "run.mp4") == tmp_path / "run.part.mp4"
    assert part_path(tmp_path / "frames.npz").suffix == ".npz"


def test_outputs_appear_only_at_commit_and_the_mark_goes(tmp_path):
    with RunFolder(tmp_path / "run", clears=("a.txt",)) as folder:
        assert (tmp_path / "run" / INCOMPLETE_MARKER).is_file()
        with pytest.raises(ValueError, match="an incomplete run"):
            check_complete(folder.path)
        folder.part(folder.path / "a.txt").write_text("new")
        assert not (folder.path / "a.txt").exists()
        folder.commit()
    assert (tmp_path / "run" / "a.txt").read_text() == "new"
    assert sorted(os.listdir(tmp_path / "run")) == [".run.lock", "a.txt"]
    check_complete(tmp_path / "run")


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(tmp_path):
    with RunFolder(tmp_path) as first:
        first.part(tmp_path / "a.txt").write_text("first")
        with pytest.raises(ValueError, match="another run is writing into this folder"):
            RunFolder(tmp_path, clears=("a.txt",)).open()
        assert (tmp_path / "a.part.txt").read_text() == "first"  # the refused writer cleared nothing
        first.commit()
    with RunFolder(tmp_path):  # released
        pass


def test_reopening_clears_only_the_named_outputs_and_their_parts(tmp_path):
    for name in ("a.txt", "a.part.txt", "notes.md"):
        (tmp_path / name).write_text("old")
    with RunFolder(tmp_path, clears=("a.txt",)) as folder:
        assert not (tmp_path / "a.txt").exists() and not (tmp_path / "a.part.txt").exists()
        assert (tmp_path / "notes.md").read_text() == "old"
        folder.commit()


def test_an_exception_removes_the_parts_and_the_mark(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with RunFolder(tmp_path) as folder:
            folder.part(tmp_path / "a.txt").write_text("half")
            raise KeyboardInterrupt
    assert sorted(os.listdir(tmp_path)) == [".run.lock"]


@pytest.mark.parametrize("make,phrase", [
    (lambda p: p.write_text("x"), "is a file, expected a folder"),
    (lambda p: None, None),
], ids=["a-file", "missing-is-made"])
def test_a_file_in_the_way_is_one_clear_error(tmp_path, make, phrase):
    path = tmp_path / "out"
    make(path)
    if phrase is None:
        RunFolder(path).open().close()
        assert path.is_dir()
    else:
        with pytest.raises(ValueError, match=phrase):
            RunFolder(path).open()
        with pytest.raises(ValueError, match="a part of the path is a file"):
            RunFolder(path / "sub").open()


def test_check_complete_names_a_missing_folder(tmp_path):
    with pytest.raises(ValueError, match="no such run folder"):
        check_complete(tmp_path / "nope")
