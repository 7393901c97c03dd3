"""examples/: each controller unchanged in twin run, a sweep, twin reenact and follower-car run --dry-run;
its failures."""
import hashlib
import json
import logging
import textwrap

import numpy as np
import pytest

from cli import main as twin
from cli.car import main as follower_car
from controller.runlog import load_run
from controller.telemetry import read_telemetry
from tests.conftest import REPO
from twin.run import run
from twin.sweep.run_axes import run_config
from twin.sweep.spec import build_spec

EXAMPLES = ("steer_on_column", "follower_other_gains", "stop_when_lost")
RECORDED = REPO / "data" / "real_runs" / "leftTurnKalman"


def _spec(name: str) -> str:
    return f"examples/{name}.py:make"


def _twin_run(tmp_path, monkeypatch, controller: str, scenario: str = "circle") -> tuple[int, dict, dict]:
    monkeypatch.chdir(REPO)
    out = tmp_path / "run"
    code = twin(["run", scenario, "--duration", "2", "--controller", controller, "--out", str(out), "--quiet"])
    return code, json.loads((out / "summary.json").read_text()), read_telemetry(out / "telemetry.csv")


@pytest.mark.parametrize("name", EXAMPLES)
def test_each_example_follows_the_circle_in_twin_run(tmp_path, monkeypatch, name):
    code, summary, log = _twin_run(tmp_path, monkeypatch, _spec(name))
    path = REPO / "examples" / f"{name}.py"
    assert code == 0 and summary["safe_stop"] is None
    assert summary["controller_file"] == str(path)
    assert summary["controller_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert summary["visible_fraction"] > 0.9, "it keeps the ball in view"
    duties = np.stack([log["duty_left"], log["duty_right"]])
    assert duties.min() >= 0 and duties.max() <= 1 and duties.max() > 0.2


def test_the_proportional_example_is_short_and_writes_its_own_column(tmp_path, monkeypatch):
    assert len((REPO / "examples" / "steer_on_column.py").read_text().splitlines()) < 30
    _, _, log = _twin_run(tmp_path, monkeypatch, _spec("steer_on_column"))
    seen = log["visible"]
    offset = (log["x_px"][seen] - 39.5) / 40
    assert np.allclose(log["offset"][seen], offset)
    right = seen & (log["offset"] > 0.05)
    assert right.any() and np.all(log["duty_left"][right] > log["duty_right"][right]), "turns towards the ball"


def test_other_gains_change_the_run(tmp_path, monkeypatch):
    _, _, mine = _twin_run(tmp_path / "a", monkeypatch, _spec("follower_other_gains"))
    code = twin(["run", "circle", "--duration", "2", "--out", str(tmp_path / "b"), "--quiet"])
    built_in = read_telemetry(tmp_path / "b" / "telemetry.csv")
    assert code == 0 and not np.array_equal(mine["duty_left"], built_in["duty_left"])
    assert np.array_equal(mine["kf_range_m"][:1], built_in["kf_range_m"][:1]), "the same filter, other gains"


BROKEN = {"nan": "        return (0.5, 0.5) if t_s < 1.0 else (float('nan'), 0.5)\n",
          "raises": "        if t_s > 1.0:\n            raise RuntimeError('my bug')\n        return (0.3, 0.3)\n"}


def _broken(tmp_path, kind: str) -> str:
    path = tmp_path / f"{kind}.py"
    path.write_text("class Mine:\n    def step(self, frame, t_s):\n" + BROKEN[kind]
                    + "\n\ndef make():\n    return Mine()\n")
    return f"{path}:make"


@pytest.mark.parametrize("kind, reason, words", [("nan", "not_finite", "are not finite"),
                                                 ("raises", "controller_error", "raised RuntimeError: my bug")])
def test_a_broken_controller_is_a_safe_stop_in_twin_run(tmp_path, monkeypatch, caplog, capsys, kind, reason, words):
    with caplog.at_level(logging.ERROR):
        code, summary, log = _twin_run(tmp_path, monkeypatch, _broken(tmp_path, kind))
    assert code == 1
    assert sorted(p.name for p in (tmp_path / "run").iterdir() if p.suffix != ".html" and p.name != ".run.lock") == [
        "params.toml", "range_angle.png", "summary.json", "telemetry.csv"]
    assert log["stop_reason"][-1] == reason and (log["duty_left"][-1], log["duty_right"][-1]) == (0.0, 0.0)
    assert 1.0 < log["t_s"][-1] < 1.3, "the run ends at the stop"
    assert words in summary["safe_stop"]
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and words in errors[0].getMessage() and errors[0].exc_info is None
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("text, words", [("examples/absent.py:make", "no such file"),
                                         ("examples/steer_on_column.py:nothing", "no callable 'nothing'"),
                                         ("examples/steer_on_column.py:np", "no callable")])
def test_a_controller_that_cannot_be_built_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path, text, words):
    monkeypatch.chdir(REPO)
    assert twin(["run", "circle", "--duration", "1", "--controller", text, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err and text.split(":")[0] in err


def test_a_sweep_test_runs_the_controller_named_in_its_spec(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    spec = build_spec({"seeds": 1, "duration_s": 1.0,
                       "test": [{"name": "mine", "scenario": "circle", "controller": _spec("stop_when_lost")}]})
    (cell,) = spec.cells
    assert cell.axes["controller"] == f"{REPO / 'examples' / 'stop_when_lost.py'}:make"
    monkeypatch.chdir(tmp_path)  # a worker in another folder runs the same file
    result = run(run_config(cell.axes))
    assert result.summary["controller"] == cell.axes["controller"] and result.summary["frames"] > 5


@pytest.mark.slow
def test_twin_reenact_with_an_example(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(REPO)
    out = tmp_path / "re"
    assert twin(["reenact", str(RECORDED), "--controller", _spec("stop_when_lost"), "--out", str(out),
                 "--quiet"]) == 0
    summary = json.loads((out / "twin" / "summary.json").read_text())
    assert summary["controller"].endswith("examples/stop_when_lost.py:make")
    log = read_telemetry(out / "twin" / "telemetry.csv")
    blind = ~log["visible"]
    assert blind.any() and set(log["stop_reason"][blind]) <= {"lost"} and not log["duty_left"][blind].any()


@pytest.mark.parametrize("name", EXAMPLES)
def test_follower_car_dry_run_with_each_example(tmp_path, monkeypatch, name):
    monkeypatch.chdir(REPO)
    code = follower_car(["run", "--dry-run", "--source", str(RECORDED), "--controller", _spec(name),
                         "--log", str(tmp_path / "car")])
    log = load_run(tmp_path / "car").log
    assert code == 0 and len(log["t_s"]) == load_run(RECORDED).n_frames
    if name == "stop_when_lost":
        blind = ~np.asarray(log["visible"], bool)
        assert blind.any() and set(log["stop_reason"][blind]) == {"lost"}
    if name == "steer_on_column":  # its own column, as in the twin
        seen = np.asarray(log["visible"], bool)
        assert np.allclose(log["offset"][seen], (log["x_px"][seen] - 39.5) / 40)


@pytest.mark.parametrize("kind", ["nan", "raises"])
def test_follower_car_safe_stops_a_broken_controller(tmp_path, monkeypatch, caplog, kind):
    with caplog.at_level(logging.INFO, logger="controller"):
        code = follower_car(["run", "--dry-run", "--source", str(RECORDED), "--controller", _broken(tmp_path, kind),
                             "--log", str(tmp_path / "car")])
    log = load_run(tmp_path / "car").log
    assert code == 1 and log["stop_reason"][-1] in ("not_finite", "controller_error")
    assert len([r for r in caplog.records if r.levelno >= logging.ERROR]) == 1


def test_a_stateless_controller_needs_no_reset(tmp_path):
    path = tmp_path / "bare.py"
    path.write_text(textwrap.dedent("""
        def make():
            class Still:
                def step(self, frame, t_s):
                    return (0.0, 0.0)
            return Still()
    """))
    from controller.loader import load
    from controller.params import preset

    controller, _ = load(f"{path}:make", preset("paper"))
    assert not hasattr(controller, "reset")


@pytest.mark.slow
def test_tune_gains_writes_a_file_the_car_accepts(tmp_path, monkeypatch, capsys):
    import importlib.util

    from controller.car.config import choose_checked

    spec = importlib.util.spec_from_file_location("tune_gains", REPO / "examples" / "tune_gains.py")
    tune = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tune)
    out = tmp_path / "tuned.toml"
    assert tune.main(["--out", str(out), "--scenarios", "left-turn-2019", "--budget", "3", "--tune-seeds", "1",
                      "--test-seeds", "2", "--duration", "2"]) == 0
    choice, _ = choose_checked(out, None)
    printed = capsys.readouterr().out
    assert "95 % interval" in printed and choice.params.steering.steer_gain > 0
    assert tune.interval(np.array([1.0, 2.0, 3.0]))[1:] == pytest.approx((2 - 2.4841, 2 + 2.4841), abs=1e-3)
