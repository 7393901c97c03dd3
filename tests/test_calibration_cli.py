"""cli/fit.py: `twin calibrate`, `twin camera-fit` and `twin motion-fit`."""
import json
from pathlib import Path

import pytest

from calibration.fit.ball_renders import BallRenders
from calibration.fit.camera_fit import write_labelled
from calibration.fit.measurements import DEFAULT_MEASUREMENTS
from cli.fit import add_commands
from controller.params import load_params, preset
from tests.cli_support import printed_value, run_command
from twin.sim.chassis_params import load_chassis, model_chassis


def _run(*argv: str) -> int:
    return run_command(add_commands, *argv)


SECTION3 = str(DEFAULT_MEASUREMENTS.with_name("twin_section3.toml"))


def _section3_text() -> str:
    """The default measurements without the recorded runs (their folders are relative to the default's)."""
    text = DEFAULT_MEASUREMENTS.read_text()
    return text[:text.index("# The car's recorded runs")]


def test_calibrate_a_users_slower_car(tmp_path, capsys):
    """A user's file: a slower car (its spins slower too) that needs less theta_0;
    the twin and the controller follow."""
    text = _section3_text()
    for old, new in (("speed_mps = 0.52", "speed_mps = 0.47"), ("speed_mps = 0.31", "speed_mps = 0.28"),
                     ("yaw_rate_dps = 130.0", "yaw_rate_dps = 118.0"),
                     ("yaw_rate_dps = -134.0", "yaw_rate_dps = -121.0"),
                     ("theta0_deg = 15.0", "theta0_deg = 5.0")):
        text = text.replace(old, new)
    measured = tmp_path / "my_car.toml"
    measured.write_text(text)
    out, report = tmp_path / "params.toml", tmp_path / "calib.json"
    assert _run("calibrate", "--measurements", str(measured), "--out", str(out), "--report", str(report),
                "--params", SECTION3, "--quiet") == 0
    printed = capsys.readouterr().out
    assert "| speed at duty 1 | 0.47 m/s |" in printed and f"wrote {out}" in printed
    table = {row["measurement"]: row for row in json.loads(report.read_text())["table"]}
    for name in ("speed at duty 1", "speed at duty 0.6",
                 "spin, left 0 / right 1 (CCW +)", "spin, left 1 / right 0 (CCW +)"):
        assert table[name]["within"], name
    assert abs(table["theta_0 that drives straight, Eq. 21"]["twin"] - 5.0) < 5.0
    params, physics = load_params(out), load_chassis(out)
    assert params.motion.speed_full_mps == pytest.approx(0.47, rel=0.02)
    default = load_chassis(SECTION3)
    assert physics.motor_constant_left_v_s_per_rad > default.motor_constant_left_v_s_per_rad  # slower: more back-EMF
    assert params.steering.desired_range_m == preset("paper").steering.desired_range_m


def test_a_car_that_slips_more_is_explained_and_fitted_with_less_grip(tmp_path, capsys):
    """Slower on the straight (0.45 / 0.25 m/s) with the report's spins: the motors alone cannot make it."""
    text = _section3_text().replace("speed_mps = 0.52", "speed_mps = 0.45")
    measured = tmp_path / "slippy.toml"
    measured.write_text(text.replace("speed_mps = 0.31", "speed_mps = 0.25"))
    assert _run("calibrate", "--measurements", str(measured), "--params", SECTION3, "--quiet") == 0
    printed = capsys.readouterr().out
    assert "spin at duties 0 / 1" in printed and "Try another tyre_friction (now 0.34)" in printed
    grip = tmp_path / "grip.toml"
    grip.write_text(Path(SECTION3).read_text().replace("tyre_friction = 0.34", "tyre_friction = 0.12"))
    report = tmp_path / "calib.json"
    assert _run("calibrate", "--measurements", str(measured), "--params", str(grip), "--report", str(report),
                "--quiet") == 0
    assert "tyre_friction (now" not in capsys.readouterr().out
    table = {row["measurement"]: row for row in json.loads(report.read_text())["table"]}
    for name in ("speed at duty 1", "speed at duty 0.6",
                 "spin, left 0 / right 1 (CCW +)", "spin, left 1 / right 0 (CCW +)"):
        assert table[name]["within"], name


def test_calibrate_refuses_a_bad_measurements_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(DEFAULT_MEASUREMENTS.read_text().replace("sigma_dps = 4.0", "sigma_dps = 0.0", 1))
    with pytest.raises(ValueError, match=r"bad\.toml: spin\[0\]\.sigma_dps: must be in \(0, 3600\], got 0\.0"):
        _run("calibrate", "--measurements", str(bad), "--quiet")


def test_a_run_entry_whose_folder_is_missing_is_one_error_naming_it_and_no_runs_leaves_them_out(tmp_path, capsys):
    """The default file copied elsewhere: its [[run]] paths are relative to it, so they point nowhere;
    --no-runs fits Section III alone and never opens them."""
    moved = tmp_path / "moved.toml"
    moved.write_text(DEFAULT_MEASUREMENTS.read_text())
    with pytest.raises(ValueError, match=r"real_runs/leftTurnKalman"):
        _run("calibrate", "--measurements", str(moved), "--quiet")
    out = tmp_path / "section3.toml"
    assert _run("calibrate", "--measurements", str(moved), "--no-runs", "--params", SECTION3, "--out", str(out),
                "--quiet") == 0
    printed = capsys.readouterr().out
    assert "run leftTurnKalman" not in printed and "target:" not in printed
    assert out.read_text().startswith(f"# Written by `twin calibrate` from {moved} without its runs.")
    assert load_chassis(out).tyre_friction == 0.34  # Section III does not fit the grip


@pytest.mark.parametrize("command", [["calibrate", "--quiet"], ["camera-fit", "photos"], ["motion-fit", "run.csv"]])
def test_an_output_into_a_missing_folder_is_refused_before_any_work(tmp_path, command):
    out = tmp_path / "no_such" / "params.toml"
    with pytest.raises(ValueError, match=r"--out .*params\.toml: no such folder"):
        _run(*command, "--out", str(out))


def test_camera_fit_from_a_folder_writes_the_constants(tmp_path, capsys):
    with BallRenders("yellow") as renders:
        folder = write_labelled(tmp_path / "photos", renders.labelled(ranges_m=(0.5, 0.8, 1.2)))
    out = tmp_path / "params.toml"
    assert _run("camera-fit", str(folder), "--out", str(out)) == 0
    printed = capsys.readouterr().out
    params = load_params(out)
    assert printed_value(printed, "alpha_x_deg_per_pct =") == pytest.approx(params.perception.alpha_x_deg_per_pct,
                                                                            abs=1e-5)
    assert params.perception.alpha_x_deg_per_pct == pytest.approx(0.495, abs=0.015)
    assert params.perception.beta0_deg == pytest.approx(-29.2, abs=0.75)
    assert load_chassis(out) == model_chassis()


def test_motion_fit_from_logged_runs(tmp_path, capsys):
    from twin.run import RunConfig, run
    from twin.scenario.catalog import get_scenario

    run(RunConfig(get_scenario("circle"), preset("paper"), duration_s=8.0), tmp_path / "circle")
    out = tmp_path / "params.toml"
    assert _run("motion-fit", str(tmp_path / "circle" / "telemetry.csv"), "--out", str(out)) == 0
    printed = capsys.readouterr().out
    params = load_params(out)
    assert printed_value(printed, "speed_full_mps    (s_R)     =") == pytest.approx(params.motion.speed_full_mps,
                                                                                    abs=1e-4)
    assert "frames above the dead band" in printed
    with pytest.raises(ValueError, match="missing.csv: no such telemetry file"):
        _run("motion-fit", str(tmp_path / "missing.csv"))
