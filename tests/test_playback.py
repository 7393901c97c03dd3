"""``twin view``'s playback: which folders it shows, the playhead, and its one-line refusals."""
from __future__ import annotations

import socket
from pathlib import Path

import numpy as np
import pytest

import cli
from twin.viz.playback import PlayedRun, Playhead, viewable_run_dir
from twin.viz.viewer_panels import PlaybackControl

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> Path:
    """A 2 s circle with its frames, as ``twin run --save-frames`` writes it."""
    from twin.run import RunConfig, run
    from twin.scenario.catalog import get_scenario

    out = tmp_path_factory.mktemp("circle")
    run(RunConfig(get_scenario("circle"), duration_s=2.0, save_frames=True), out)
    return out


def test_a_twin_run_is_shown_with_its_poses_and_frames(recorded_run):
    played = PlayedRun.load(recorded_run)
    n = len(played.columns["t_s"])
    assert n > 10 and played.camera.shape[0] == n and played.masks.shape[0] == n
    assert played.ball == "yellow"


def test_a_reenactment_shows_its_twin_run(recorded_run, tmp_path):
    (tmp_path / "reenact.json").write_text("{}")
    (tmp_path / "twin").symlink_to(recorded_run, target_is_directory=True)
    assert viewable_run_dir(tmp_path) == tmp_path / "twin"


def test_a_recorded_2019_run_says_to_reenact_it_first(real_runs):
    with pytest.raises(ValueError, match="re-enact it first: twin reenact") as err:
        PlayedRun.load(real_runs / "leftTurnKalman")
    assert "\n" not in str(err.value)


def test_a_sweep_folder_says_which_cells_can_be_shown(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "results.csv").write_text("key\n")
    with pytest.raises(ValueError, match="runs/KEY"):
        viewable_run_dir(tmp_path)


def test_the_playhead_plays_pauses_seeks_and_stops_at_the_end():
    t = np.arange(0.0, 3.01, 0.1)
    playhead = Playhead(t, speed=2.0)
    playhead.advance(0.5)
    assert playhead.position_s == pytest.approx(1.0)
    playhead.apply(PlaybackControl(playing=False))
    playhead.advance(1.0)
    assert playhead.position_s == pytest.approx(1.0)
    playhead.apply(PlaybackControl(seek_s=2.25))
    i, j, w = playhead.rows()
    assert (t[i], t[j], w) == (pytest.approx(2.2), pytest.approx(2.3), pytest.approx(0.5))
    playhead.apply(PlaybackControl(seek_s=99.0, playing=True))
    playhead.advance(1.0)
    assert playhead.position_s == pytest.approx(0.0 + 2.0)  # play at the end starts again
    playhead.advance(10.0)
    assert (playhead.position_s, playhead.playing) == (pytest.approx(3.0), False)


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err


def test_a_port_in_use_is_one_line(recorded_run, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert cli.main(["view", str(recorded_run), "--port", str(port)]) == cli.EXIT_USAGE
    assert f"--port {port}" in _one_line(capsys)


def test_a_browser_that_never_connects_is_one_line(recorded_run, capsys):
    assert cli.main(["view", str(recorded_run), "--port", "0", "--connect-timeout", "0.5"]) == cli.EXIT_USAGE
    assert "no browser opened http://127.0.0.1:" in _one_line(capsys)


def test_another_host_is_warned_about(recorded_run, capsys):
    assert cli.main(["view", str(recorded_run), "--host", "0.0.0.0", "--connect-timeout", "0.5"]) == cli.EXIT_USAGE
    assert "warning: --host 0.0.0.0: the viewer has no authentication" in capsys.readouterr().out
