"""A plain (non-editable) install carries the models and data files, not only a checkout."""
import subprocess
import sys
import zipfile

from tests.conftest import REPO


def test_wheel_holds_every_model_and_data_file(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "--quiet", "-w", str(tmp_path)],
                   check=True, capture_output=True, text=True)
    wheel = next(tmp_path.glob("*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {p.relative_to(REPO).as_posix() for p in (REPO / "models").rglob("*") if p.suffix in (".xml", ".md")}
    expected.add("calibration/fit/measurements_2019.toml")
    expected |= {p.relative_to(REPO).as_posix()
                 for p in (REPO / "twin" / "scenario" / "scenario_data").iterdir()}  # the 2019 scenarios
    assert "twin/scenario/scenario_data/left-turn-2019.leader_path.csv" in expected
    assert any(name.endswith(".xml") for name in expected)
    assert expected <= names, sorted(expected - names)
    for package in ("controller", "twin", "calibration", "cli", "models"):
        assert f"{package}/__init__.py" in names
