"""twin/sweep/spec.py and twin/sweep/run_axes.py: a spec's cells, their keys, and one clear line for a bad spec."""
import json

import pytest

from cli import main
from twin.sim.chassis_params import model_chassis
from twin.sweep.run_axes import parse_setting, run_config
from twin.sweep.spec import build_spec

TEST = [{"name": "a", "scenario": "straight"}]


def test_cells_are_tests_times_grid_times_samples_times_seeds():
    spec = build_spec({"seeds": 3, "test": TEST + [{"name": "b", "scenario": "straight", "kalman": False}],
                       "grid": {"camera": {"rate_hz": [8.0, 12.0]}},
                       "random": {"samples": 2, "seed": 1, "camera": {"latency_s": [0.05, 0.2]}}})
    assert len(spec.cells) == 2 * 2 * 2 * 3
    assert len({c.key for c in spec.cells}) == len(spec.cells)
    assert {"test", "camera.rate_hz", "camera.latency_s"} <= set(spec.swept)
    latencies = {c.axes["camera.latency_s"] for c in spec.cells}
    assert len(latencies) == 2 and all(0.05 <= v <= 0.2 for v in latencies)
    again = build_spec({"seeds": 3, "test": TEST, "grid": {"camera": {"rate_hz": [8.0, 12.0]}}})
    assert again.cells[0].key == build_spec({"seeds": 1, "test": TEST,
                                             "grid": {"camera": {"rate_hz": [8.0]}}}).cells[0].key


def test_randomisation_is_drawn_per_seed_the_same_for_every_test():
    spec = build_spec({"seeds": 4, "test": TEST + [{"name": "b", "scenario": "left-turn"}],
                       "randomize": {"seed": 5, "scene": {"light_level": [0.5, 1.5]},
                                     "twin": {"tyre_friction": {"scale": [0.9, 1.1]}}}})
    by_test = {t: [c.axes for c in spec.cells if c.test == t] for t in ("a", "b")}
    assert [x["scene.light_level"] for x in by_test["a"]] == [x["scene.light_level"] for x in by_test["b"]]
    base = model_chassis().tyre_friction
    grips = [x["twin.tyre_friction"] for x in by_test["a"]]
    assert len(set(grips)) == 4 and all(0.9 * base <= g <= 1.1 * base for g in grips)
    assert run_config(by_test["a"][0]).chassis.tyre_friction == grips[0]


@pytest.mark.parametrize("data, phrase", [
    ({"test": TEST, "grid": {"camera": {"rate_hzz": [1.0]}}}, "grid.camera.rate_hzz: unknown axis"),
    ({"test": TEST, "grid": {"colour": [1]}}, "grid.colour: unknown axis"),
    ({"test": TEST, "grid": {"params": {"steering": {"nope": [1]}}}}, "grid.params.steering.nope: unknown axis"),
    ({"test": TEST, "grid": {"camera": {"rate_hz": []}}}, "grid.camera.rate_hz: empty list"),
    ({"test": TEST, "random": {"samples": 2, "camera": {"latency_s": [0.3, 0.1]}}},
     "random.camera.latency_s: min 0.3 > max 0.1"),
    ({"test": TEST, "randomize": {"scene": {"light_level": {"scale": [1.2, 0.8]}}}},
     "randomize.scene.light_level: min 1.2 > max 0.8"),
    ({"test": [{"scenario": "straight", "fault": {"stall_start_s": 12.0, "stall_duration_s": 1.0}}]},
     "fault.stall_start_s: 12.0 s is past the run's 10 s"),
    ({"test": [{"scenario": "straight", "duration_s": 3.0, "fault": {"motor_factor": 0.0, "motor_fault_s": 3.0}}]},
     "fault.motor_fault_s: 3.0 s is past the run's 3 s"),
    ({"test": TEST, "seeds": 0}, "seeds: expected a whole number in 1-100000, got 0"),
    ({"seeds": 2}, "test: expected one or more [[test]] tables"),
    ({"test": TEST + TEST}, "makes the same runs as test a"),
])
def test_a_bad_spec_is_one_line_naming_the_key(tmp_path, capfd, data, phrase):
    with pytest.raises(ValueError) as err:
        build_spec(data)
    assert phrase in str(err.value)
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(_toml_lines(data)))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    line = capfd.readouterr().err
    assert line.count("\n") == 1 and phrase in line and str(path) in line
    assert not (tmp_path / "out").exists()


def _toml_lines(data, prefix=""):
    """A small TOML writer for the specs above (nested tables, [[test]] arrays, scalars and lists)."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for item in value:
                lines.append(f"[[{prefix}{key}]]")
                lines += _toml_lines(item, "")
        else:
            lines.insert(0, f"{key} = {json.dumps(value)}")
    for key, value in tables:
        flat = _flat(value)
        lines.append(f"[{prefix}{key}]")
        lines += [f"{k} = {json.dumps(v) if not isinstance(v, dict) else '{scale = ' + json.dumps(v['scale']) + '}'}"
                  for k, v in flat.items()]
    return lines


def _flat(table, prefix=""):
    out = {}
    for k, v in table.items():
        if isinstance(v, dict) and set(v) != {"scale"}:
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def test_twin_run_set_parses_toml_values_and_refuses_unknown_axes():
    assert parse_setting("fault.drop_probability=0.1") == ("fault.drop_probability", 0.1)
    assert parse_setting("fault.motor_side=right") == ("fault.motor_side", "right")
    assert parse_setting("twin.pwm_on_enable=false") == ("twin.pwm_on_enable", False)
    with pytest.raises(ValueError, match="fault.drop: unknown axis"):
        parse_setting("fault.drop=0.1")
    with pytest.raises(ValueError, match="expected AXIS=VALUE"):
        parse_setting("fault.drop_probability")
    with pytest.raises(ValueError, match="--set seed: use twin run's own option"):
        parse_setting("seed=3")


def test_a_claim_on_an_unknown_test_is_refused_before_any_run(tmp_path, capfd):
    path = tmp_path / "claims.toml"
    path.write_text('[[test]]\nname = "a"\nscenario = "straight"\n[[claims.claim]]\nkind = "mean"\n'
                    'outcome = "mean_range_m"\ntests = ["b"]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "claims.claim[0].tests: no test named 'b'" in err
    assert not (tmp_path / "out").exists()


def test_the_shipped_fig5_spec_has_five_tests_of_50_seeds_and_three_claims():
    from tests.conftest import REPO
    from twin.sweep.spec import load_spec

    spec = load_spec(REPO / "sweeps" / "fig5_claims.toml")
    assert len(spec.cells) == 250 and len({c.test for c in spec.cells}) == 5
    assert len(spec.claims["claim"]) == 3


def test_a_cell_s_run_records_its_preset_as_twin_run_does():
    config = run_config({"scenario": "straight", "preset": "flown2019", "kalman": False, "seed": 2, "duration_s": 1.0})
    assert config.preset_name == "flown2019" and not config.params.tracker.enabled and config.seed == 2


def test_an_edited_controller_file_makes_new_cells_so_resume_never_mixes_two_versions(tmp_path):
    path = tmp_path / "mine.py"
    path.write_text("def make():\n    return lambda frame, t_s: (0.5, 0.5)\n")
    data = {"seeds": 2, "test": [{"name": "a", "scenario": "straight", "controller": f"{path}:make"}]}
    before = [cell.key for cell in build_spec(data).cells]
    assert before == [cell.key for cell in build_spec(data).cells]  # the same file: the same cells
    path.write_text("def make():\n    return lambda frame, t_s: (0.6, 0.6)\n")
    after = [cell.key for cell in build_spec(data).cells]
    assert not set(before) & set(after)
