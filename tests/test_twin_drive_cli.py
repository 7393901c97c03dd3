"""cli/drive.py: `twin drive` prints what measure_motion measures, from a start clear of the room."""
import pytest

from cli.drive import DRIVE_STARTS, add_commands
from tests.cli_support import printed_value, run_command
from twin.sim.fixed_duty_motion import ORIGIN, SETTLE_S, measure_motion
from twin.sim.physics import TwinPhysics


def _run(*argv: str) -> int:
    return run_command(add_commands, *argv)


def test_drive_prints_the_steady_motion(capsys):
    assert _run("drive", "--duty-left", "0.8", "--duty-right", "1.0", "--duration", "3.5") == 0
    out = capsys.readouterr().out
    motion = measure_motion(TwinPhysics.from_world(), 0.8, 1.0, start=DRIVE_STARTS[0])
    assert printed_value(out, "forward speed") == pytest.approx(motion.speed_mps, abs=0.001)
    assert printed_value(out, "yaw rate") == pytest.approx(motion.yaw_rate_dps, abs=0.1)
    assert printed_value(out, "turn radius") == pytest.approx(motion.turn_radius_m, rel=0.01)
    assert "to the left" in out and "V out of the L293D" in out


def test_drive_measures_a_spin_from_the_rooms_middle(capsys):
    # From the west start a spin drifts into the shelf; the drive moves to the middle of the room.
    assert measure_motion(TwinPhysics.from_world(), 0.0, 1.0, measure_s=2.0, start=DRIVE_STARTS[0]).bumped
    assert _run("drive", "--duty-left", "0", "--duty-right", "1", "--duration", "3.5") == 0
    out = capsys.readouterr().out
    # the drive's own window: the last 3.5 s - SETTLE_S (a spin at this grip still gains 0.2 % after 1 s)
    motion = measure_motion(TwinPhysics.from_world(), 0.0, 1.0, measure_s=3.5 - SETTLE_S, start=ORIGIN)
    assert "from rest at (0, 0) m" in out
    assert printed_value(out, "yaw rate") == pytest.approx(motion.yaw_rate_dps, abs=0.1)
    # The model's spin from rest: 115.6 deg/s (2026-12-15), 11 % under Section III's 130, the conflict with the
    # recorded runs' pivot (models/follower/README.md); calibration/fit/twin_section3.toml spins at 129.0.
    assert printed_value(out, "yaw rate") == pytest.approx(115.6, rel=0.03)


def test_drive_below_the_dead_band_stands_still(capsys):
    # Both sides start at 0.575 on a mean motor (the dead band's static friction); the right side's motors,
    # 13 % stiffer, break away from about 0.54, so at 0.55 the car creeps round its left side (0.001 m/s, just
    # over 0.5 deg/s); at 0.52 neither side moves.
    assert _run("drive", "--duty-left", "0.52", "--duty-right", "0.52", "--duration", "2") == 0
    out = capsys.readouterr().out
    assert printed_value(out, "forward speed") < 0.005 and "turn radius    none: the car does not move" in out


def test_drive_uses_the_params_files_twin_table(tmp_path, capsys):
    path = tmp_path / "weak_battery.toml"
    path.write_text("[twin]\nbattery_emf_v = 7.5\n")  # a run-down battery: 4.5 V out of the L293D
    assert _run("drive", "--duty-left", "1", "--duty-right", "1", "--params", str(path)) == 0
    weak = printed_value(capsys.readouterr().out, "forward speed")
    _run("drive", "--duty-left", "1", "--duty-right", "1")
    fresh = printed_value(capsys.readouterr().out, "forward speed")
    assert weak == pytest.approx(0.75 * fresh, rel=0.05)


@pytest.mark.parametrize("argv,message", [
    (["--duty-left", "1.2", "--duty-right", "1"], "--duty-left: a duty must be in"),
    (["--duty-left", "1", "--duty-right", "1", "--duration", "0"], "--duration: must be in"),
    (["--duty-left", "1", "--duty-right", "1", "--duration", "11"], "--duration: must be in"),
])
def test_drive_refuses_bad_input(argv, message):
    with pytest.raises(ValueError, match=message):
        _run("drive", *argv)
