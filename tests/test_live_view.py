"""``twin run --view``'s observer: the run is the same with the viewer, paced at its speed, refused in one line."""
from __future__ import annotations

import socket

import numpy as np
import pytest

import cli
from twin.run import RunConfig, run
from twin.scenario.catalog import get_scenario
from twin.viz.live_view import LiveView, parse_speed
from twin.viz.web_viewer import ViewOptions

NO_WAIT = ViewOptions(connect_timeout_s=0)


def test_the_viewer_does_not_change_the_run():
    config = RunConfig(get_scenario("circle"), duration_s=2.0)
    plain = run(config)
    with LiveView(NO_WAIT, speed=None) as live:
        viewed = run(config, observer=live)
        assert live.view.url.startswith("http://127.0.0.1:")
    assert plain.columns.keys() == viewed.columns.keys()
    for name, values in plain.columns.items():
        np.testing.assert_array_equal(values, viewed.columns[name], err_msg=name)


def test_the_run_is_paced_at_its_speed():
    config = RunConfig(get_scenario("circle"), duration_s=1.0)
    with LiveView(NO_WAIT, speed=0.5) as live:
        result = run(config, observer=live)
    simulated_s = result.columns["t_s"][-1] - result.columns["t_s"][0]
    assert result.summary["wall_s"] >= simulated_s / 0.5  # the loop's own time: unpaced it is about 0.1 s


@pytest.mark.parametrize("text, speed", [("1", 1.0), ("2.5", 2.5), ("max", None), ("MAX", None)])
def test_speeds(text, speed):
    assert parse_speed(text) == speed


@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "fast", "1e9"])
def test_bad_speeds_name_the_option(text):
    with pytest.raises(ValueError, match="--speed"):
        parse_speed(text)


def test_a_port_in_use_stops_the_run_before_it_starts(tmp_path, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code = cli.main(["run", "circle", "--view", "--port", str(port), "--duration", "1", "--out", str(tmp_path)])
    assert code == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert f"--port {port}" in err and "\n" not in err
    assert not (tmp_path / "telemetry.csv").exists()


def test_viewer_options_need_view(tmp_path, capsys):
    assert cli.main(["run", "circle", "--speed", "2", "--out", str(tmp_path)]) == cli.EXIT_USAGE
    assert "--view" in capsys.readouterr().err
