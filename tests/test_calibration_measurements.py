"""calibration/fit/measurements.py: the default set is the report's, bad files are refused by name."""
import tomllib

import pytest

from calibration.fit.measurements import DEFAULT_MEASUREMENTS, load_measurements, measurements_from_dict


def test_default_set_is_the_reports_section_iii():
    m = load_measurements()
    assert {(s.duty, s.speed_mps) for s in m.straight} == {(1.0, 0.52), (0.6, 0.31), (0.55, 0.0)}
    assert {(s.duty_left, s.duty_right, s.yaw_rate_dps) for s in m.spin} == {(0.0, 1.0, 130.0), (1.0, 0.0, -134.0)}
    assert m.speed_decay.s_d == 5.0 and m.straight_correction.theta0_deg == 15.0
    assert (m.camera.alpha_x_deg_per_pct, m.camera.beta0_deg, m.camera.range_const_m) == (0.495, -29.2, 0.59)
    assert (m.ball.yellow_area_pct_at_1m, m.ball.green_area_pct_at_1m) == (0.59, 0.48)


def test_default_runs_are_the_shipped_2019_runs_relative_to_the_file():
    runs = load_measurements().run
    assert [(r.path.parent.resolve(), r.path.name) for r in runs] == [
        (DEFAULT_MEASUREMENTS.parents[2] / "data" / "real_runs", name)
        for name in ("leftTurnKalman", "sporadicObscurationNoKalman")]
    assert all((r.path / "telemetry.csv").is_file() and r.sigma_dps == 20.0 for r in runs)


def test_runs_are_optional_and_relative_to_the_given_folder(tmp_path):
    data = _default()
    data.pop("run")
    assert measurements_from_dict(data).run == ()
    data["run"] = [{"path": "runs/a", "sigma_dps": 5}]
    assert measurements_from_dict(data, tmp_path).run[0].path == tmp_path / "runs" / "a"


def _default():
    return tomllib.loads(DEFAULT_MEASUREMENTS.read_text())


@pytest.mark.parametrize("edit,message", [
    (lambda d: d["straight"][1].update(sigma_mps=0.0), r"straight\[1\]\.sigma_mps: must be in \(0, 10\], got 0\.0"),
    (lambda d: d["straight"][0].update(duty=1.5), r"straight\[0\]\.duty: must be in \[0, 1\], got 1\.5"),
    (lambda d: d["spin"][0].pop("yaw_rate_dps"), r"spin\[0\]\.yaw_rate_dps: missing"),
    (lambda d: d["spin"][1].update(rate=3), r"spin\[1\]\.rate: unknown key"),
    (lambda d: d["camera"].update(beta0_deg=float("nan")), r"camera\.beta0_deg: must be finite, got nan"),
    (lambda d: d["camera"].update(range_const_m="far"), r"camera\.range_const_m: expected a number, got 'far'"),
    (lambda d: d["camera"].update(beta0_deg=-120.0), r"camera\.beta0_deg: must be in \[-90, 90\], got -120\.0"),
    (lambda d: d["ball"].update(green_area_pct_at_1m=150.0),
     r"ball\.green_area_pct_at_1m: must be in \[0, 100\], got 150\.0"),
    (lambda d: d["spin"][0].update(sigma_dps=1e4), r"spin\[0\]\.sigma_dps: must be in \(0, 3600\], got 10000\.0"),
    (lambda d: d["straight"][0].update(duty=True), r"straight\[0\]\.duty: expected a number, got True"),
    (lambda d: d.pop("ball"), r"ball: missing table"),
    (lambda d: d.update(wheels={}), r"wheels: unknown table"),
    (lambda d: d.update(straight=[]), r"straight: expected one or more"),
    (lambda d: d["run"][0].update(sigma_dps=0), r"run\[0\]\.sigma_dps: must be in \(0, 3600\], got 0"),
    (lambda d: d["run"][0].pop("sigma_dps"), r"run\[0\]\.sigma_dps: missing"),
    (lambda d: d["run"][1].update(path=3), r"run\[1\]\.path: expected a non-empty string, got 3"),
    (lambda d: d["run"][0].update(speed=1), r"run\[0\]\.speed: unknown key"),
    (lambda d: d.update(run={"path": "x"}), r"run: expected \[\[run\]\] entries"),
])
def test_bad_entries_are_named(edit, message):
    data = _default()
    edit(data)
    with pytest.raises(ValueError, match=message):
        measurements_from_dict(data)


def test_bad_file_names_the_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[[straight]\n")
    with pytest.raises(ValueError, match="mine.toml: not valid TOML"):
        load_measurements(path)
    with pytest.raises(ValueError, match="no such measurements file"):
        load_measurements(tmp_path / "nope.toml")


def test_every_entry_declares_its_unit_bound_and_equation():
    """Measurements are checked by the same metadata loop as the controller's params (controller.fields)."""
    import dataclasses

    from calibration.fit.measurements import Measurements

    m = load_measurements()
    for table in dataclasses.fields(Measurements):
        entries = getattr(m, table.name)
        for entry in entries if isinstance(entries, tuple) else (entries,):
            for f in dataclasses.fields(entry):
                assert f.metadata["unit"] and f.metadata["eq"], f"{table.name}.{f.name}"
                if f.name in ("path", "overhead_track") or getattr(entry, f.name) is None:
                    continue  # a [[run]]'s folder and video track: text, checked by measurements._run; None: not given
                assert getattr(entry, f.name) in f.metadata["bound"] and isinstance(getattr(entry, f.name), float)
