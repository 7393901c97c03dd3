"""twin/sim/chassis_params.py: the [twin] table, its validation, and its way into the compiled twin."""
import dataclasses
import math

import mujoco
import pytest

from controller.params import load_params, preset, read_params_file
from models import MODELS_DIR
from twin.sim.chassis_params import (
    ChassisParams,
    chassis_from_dict,
    file_chassis,
    load_chassis,
    model_chassis,
    params_text,
)
from twin.sim.physics import TwinPhysics
from twin.sim.world import WorldOptions


def test_the_defaults_are_the_mjcf_files():
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "follower" / "follower.xml"))
    physics = model_chassis()
    gains = {model.actuator(f"motor_{w}").name: model.actuator(f"motor_{w}").gainprm[:2] for w in ("fl", "rr")}
    assert gains["motor_fl"] == pytest.approx([physics.motor_resistance_ohm, physics.motor_constant_left_v_s_per_rad])
    assert gains["motor_rr"] == pytest.approx([physics.motor_resistance_ohm, physics.motor_constant_right_v_s_per_rad])
    assert model.geom("wheel_fl").friction[0] == pytest.approx(physics.tyre_friction)
    assert physics.battery_emf_v == 9.0 and physics.bridge_drop_v == 3.0  # Section III: 9 V in, 6 V out


def test_world_options_carry_the_physics_into_the_compiled_model():
    changed = dataclasses.replace(model_chassis(), motor_constant_right_v_s_per_rad=0.3, tyre_friction=0.5,
                                  gear_static_friction_nm=0.09, battery_resistance_ohm=2.5)
    m = TwinPhysics.from_world(WorldOptions(chassis=changed)).model.ptr
    assert m.actuator("follower/motor_fr").gainprm[1] == pytest.approx(0.3)
    assert m.actuator("follower/motor_fl").gainprm[1] == pytest.approx(changed.motor_constant_left_v_s_per_rad)
    assert m.actuator("follower/motor_rl").biasprm[4] == pytest.approx(0.09)  # LuGre static level
    assert m.geom("follower/wheel_rr").friction[0] == pytest.approx(0.5)
    assert m.numeric("follower/battery_resistance_ohm").data[0] == pytest.approx(2.5)


def test_the_front_axle_toe_turns_both_front_wheels_and_only_them():
    toed = dataclasses.replace(model_chassis(), front_axle_toe_deg=-2.0)
    m = TwinPhysics.from_world(WorldOptions(chassis=toed)).model.ptr
    half = math.radians(-2.0) / 2  # a yaw quaternion is (cos(a/2), 0, 0, sin(a/2))
    for wheel in ("wheel_fl", "wheel_fr"):
        assert m.body(f"follower/{wheel}").quat == pytest.approx([math.cos(half), 0, 0, math.sin(half)])
    for wheel in ("wheel_rl", "wheel_rr"):
        assert m.body(f"follower/{wheel}").quat == pytest.approx([1, 0, 0, 0])


def test_a_params_file_sets_some_fields_and_keeps_the_rest(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text('preset = "flown2019"\n[steering]\ndesired_range_m = 0.4\n'
                    "[twin]\ntyre_friction = 0.6\npwm_on_enable = true\n")
    physics = load_chassis(path)
    assert physics.tyre_friction == 0.6 and physics.pwm_on_enable is True
    assert physics.motor_resistance_ohm == model_chassis().motor_resistance_ohm
    assert load_params(path).steering.desired_range_m == 0.4  # the controller skips [twin]
    assert load_chassis(tmp_path / "car.toml") == physics


def test_a_file_without_twin_table_gives_the_model(tmp_path):
    path = tmp_path / "controller_only.toml"
    path.write_text("[steering]\ntheta0_deg = 10\n")
    assert load_chassis(path) == model_chassis()
    assert file_chassis(read_params_file(path)) is None   # the run is on the model's physics, not the file's


def test_a_complete_params_file_round_trips_on_any_default_preset(tmp_path):
    physics = dataclasses.replace(model_chassis(), pwm_on_enable=True, gear_coulomb_friction_nm=0.0)
    path = tmp_path / "params.toml"
    for name in ("paper", "flown2019"):
        path.write_text(params_text(preset(name), physics, "a test"))
        assert load_chassis(path) == physics
        # paper's inner cutoff is None, which TOML cannot hold: the file's preset line keeps it paper's
        assert read_params_file(path).params(preset("flown2019")) == preset(name)


@pytest.mark.parametrize("table,message", [
    ({"tyre_friction": 0.0}, r"twin\.tyre_friction: must be in \(0, 10\], got 0\.0"),
    ({"tyre_friction": 50.0}, r"twin\.tyre_friction: must be in \(0, 10\], got 50\.0"),
    ({"battery_resistance_ohm": -1.0}, r"twin\.battery_resistance_ohm: must be in \[0, 100\], got -1\.0"),
    ({"motor_constant_left_v_s_per_rad": "strong"},
     r"twin\.motor_constant_left_v_s_per_rad: expected a number, got 'strong'"),
    ({"gear_stribeck_radps": float("inf")}, r"twin\.gear_stribeck_radps: must be finite, got inf"),
    ({"pwm_on_enable": 1}, r"twin\.pwm_on_enable: expected true or false"),
    ({"bridge_drop_v": 9.5}, r"twin\.bridge_drop_v: must be below battery_emf_v"),
    ({"gear_static_friction_nm": 0.001, "gear_coulomb_friction_nm": 0.002},
     r"twin\.gear_static_friction_nm: must be >="),
    ({"wheel_count": 4}, r"twin\.wheel_count: unknown key"),
    ({"front_axle_toe_deg": 12.0}, r"twin\.front_axle_toe_deg: must be in \[-10, 10\], got 12\.0"),
    ({"front_axle_toe_deg": float("nan")}, r"twin\.front_axle_toe_deg: must be finite, got nan"),
])
def test_bad_entries_are_named(table, message):
    with pytest.raises(ValueError, match=message):
        chassis_from_dict(table)


def test_bad_file_names_the_file_and_the_entry(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[twin]\ntyre_friction = -0.3\n")
    with pytest.raises(ValueError, match=r"mine\.toml: twin\.tyre_friction: must be in \(0, 10\], got -0\.3"):
        load_chassis(path)
    with pytest.raises(ValueError, match=r"missing\.toml: no such params file"):
        load_chassis(tmp_path / "missing.toml")


def test_physics_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        model_chassis().tyre_friction = 1.0  # type: ignore[misc]
    assert isinstance(model_chassis(), ChassisParams)


def test_every_field_declares_its_unit_bound_and_equation():
    """The [twin] table is checked by the same metadata loop as the controller's params (controller.fields)."""
    for f in dataclasses.fields(ChassisParams):
        assert f.metadata.get("eq"), f.name
        assert f.metadata.get("flag") or (f.metadata["unit"] and getattr(model_chassis(), f.name)
                                          in f.metadata["bound"]), f.name
