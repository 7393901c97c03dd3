"""The follower's physical parameters: the ``[twin]`` table of a params file.

``ChassisParams`` holds the numbers the calibration fits (``twin calibrate``) and a user may
set: battery and L293D (``twin.sim.supply``), the motors, the gearbox friction and the tyres. Its
defaults are read from ``models/follower/follower.xml``, which stays the one source of each
number (its README says where each comes from and how faithful it is); ``apply_chassis``
writes a ``ChassisParams`` back into a parsed follower before ``twin.sim.world`` compiles it.

>>> chassis = load_chassis("params.toml")            # doctest: +SKIP
>>> WorldOptions(chassis=chassis)                     # doctest: +SKIP
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional

from controller.fields import REQUIRED, check_fields, flag, number, replace_from_table
from controller.params import BASE_PRESET, OTHER_OWNERS, Params, ParamsFile, params_to_dict, read_params_file
from controller.tomlfile import dumps_tables
from models import MODELS_DIR
from twin.sim.supply import Supply

if TYPE_CHECKING:  # the dataclass and its table are plain data: `twin run --help` lists them without dm_control
    from dm_control import mjcf

FOLLOWER_XML = MODELS_DIR / "follower" / "follower.xml"
TABLE = "twin"
"""The twin's table of a params file (one of the tables the controller leaves to its owners)."""
assert TABLE in OTHER_OWNERS


@dataclass(frozen=True)
class ChassisParams:
    """Physical parameters of the follower (Section III); torques and speeds at the wheel.

    Each field's bound is in its metadata (``controller.fields``); the defaults come from the model.
    """

    battery_emf_v: float = number(REQUIRED, "V", 0, 100, "Section III", low_open=True)
    """EMF of the 9 V alkaline battery that feeds the L293D's motor supply."""
    battery_resistance_ohm: float = number(REQUIRED, "ohm", 0, 100, "Section III")
    """Its internal resistance, shared by the four motors."""
    bridge_drop_v: float = number(REQUIRED, "V", 0, 100, "Section III")
    """Voltage the L293D's two Darlington outputs lose (the report: 9 V in, about 6 V out)."""
    pwm_on_enable: bool = flag(REQUIRED, "Section III")
    """The PWM drives the L293D's enable pins (``controller.car``: the motors coast between pulses)
    rather than its inputs (the motors shorted between pulses: the report's time-average voltage)."""
    motor_constant_left_v_s_per_rad: float = number(REQUIRED, "V s/rad", 0, 10, "Section III", low_open=True)
    """Back-EMF (= torque) constant of each left motor, referred to the wheel through its 1:48 gearbox."""
    motor_constant_right_v_s_per_rad: float = number(REQUIRED, "V s/rad", 0, 10, "Section III", low_open=True)
    """The same for each right motor: the sides differ (130 vs 134 deg/s spins, theta_0 = 15 deg)."""
    motor_resistance_ohm: float = number(REQUIRED, "ohm", 0, 1000, "Section III", low_open=True)
    """Terminal resistance of one motor (winding and brushes)."""
    gear_coulomb_friction_nm: float = number(REQUIRED, "N m", 0, 10, "Section III")
    """Running friction of a gearbox at the wheel (LuGre Coulomb level)."""
    gear_static_friction_nm: float = number(REQUIRED, "N m", 0, 10, "Eq. 8", low_open=True)
    """Breakaway friction of a gearbox at the wheel (LuGre static level): the dead band of Eq. 8."""
    gear_stribeck_radps: float = number(REQUIRED, "rad/s", 0, 1000, "Section III", low_open=True)
    """Wheel speed over which the friction falls from static to Coulomb."""
    tyre_friction: float = number(REQUIRED, "sliding coefficient", 0, 10, "Section III", low_open=True)
    """Sliding friction coefficient of the tyres on the laminate floor."""
    front_axle_toe_deg: float = number(REQUIRED, "deg", -10, 10, "Eq. 21")
    """Yaw of the front axle against the rear one, positive pointing left: a cheap chassis' axles are
    not quite parallel, and the car curves at equal duties (what theta_0 = 15 deg corrects)."""

    def __post_init__(self) -> None:
        check_fields(self, TABLE)
        if self.bridge_drop_v >= self.battery_emf_v:
            raise ValueError(f"{TABLE}.bridge_drop_v: must be below battery_emf_v ({self.battery_emf_v!r}), "
                             f"got {self.bridge_drop_v!r}")
        if self.gear_static_friction_nm < self.gear_coulomb_friction_nm:
            raise ValueError(f"{TABLE}.gear_static_friction_nm: must be >= gear_coulomb_friction_nm "
                             f"({self.gear_coulomb_friction_nm!r}), got {self.gear_static_friction_nm!r}")

    @property
    def supply(self) -> Supply:
        """The battery and the L293D as ``twin.sim.supply`` computes them."""
        return Supply(self.battery_emf_v, self.battery_resistance_ohm, self.bridge_drop_v, self.pwm_on_enable)


# ---------------------------------------------------------------- where each field lives in follower.xml

@dataclass(frozen=True)
class _Slot:
    get: Callable[[mjcf.RootElement], float]
    put: Callable[[mjcf.RootElement, float], None]


def _numeric(name: str, kind: type = float) -> _Slot:
    def put(model: mjcf.RootElement, value: float) -> None:
        model.find("numeric", name).data = [float(value)]
    return _Slot(lambda model: kind(model.find("numeric", name).data[0]), put)


def _motor(model: mjcf.RootElement, motor_class: str = "tt_motor") -> Any:
    return model.find("default", motor_class).dcmotor


def _motorconst(motor_class: str) -> _Slot:
    def put(model: mjcf.RootElement, value: float) -> None:
        _motor(model, motor_class).motorconst = [value, value]
    return _Slot(lambda model: float(_motor(model, motor_class).motorconst[0]), put)


def _lugre(index: int) -> _Slot:
    def put(model: mjcf.RootElement, value: float) -> None:
        lugre = list(_motor(model).lugre)
        lugre[index] = value
        _motor(model).lugre = lugre
    return _Slot(lambda model: float(_motor(model).lugre[index]), put)


def _resistance() -> _Slot:
    def put(model: mjcf.RootElement, value: float) -> None:
        _motor(model).resistance = value
    return _Slot(lambda model: float(_motor(model).resistance), put)


def _tyre_friction() -> _Slot:
    def geom(model: mjcf.RootElement) -> Any:
        return model.find("default", "tyre_contact").geom

    def put(model: mjcf.RootElement, value: float) -> None:
        geom(model).friction = [value, *geom(model).friction[1:]]
    return _Slot(lambda model: float(geom(model).friction[0]), put)


def _front_axle_toe() -> _Slot:
    def put(model: mjcf.RootElement, value: float) -> None:
        for wheel in ("wheel_fl", "wheel_fr"):
            model.find("body", wheel).euler = [0.0, 0.0, value]
    return _Slot(lambda model: float(model.find("body", "wheel_fl").euler[2]), put)


_SLOTS: dict[str, _Slot] = {
    "battery_emf_v": _numeric("battery_emf_v"),
    "battery_resistance_ohm": _numeric("battery_resistance_ohm"),
    "bridge_drop_v": _numeric("bridge_drop_v"),
    "pwm_on_enable": _numeric("pwm_on_enable", bool),
    "motor_constant_left_v_s_per_rad": _motorconst("tt_motor"),
    "motor_constant_right_v_s_per_rad": _motorconst("tt_motor_right"),
    "motor_resistance_ohm": _resistance(),
    "gear_coulomb_friction_nm": _lugre(2),
    "gear_static_friction_nm": _lugre(3),
    "gear_stribeck_radps": _lugre(4),
    "tyre_friction": _tyre_friction(),
    "front_axle_toe_deg": _front_axle_toe(),
}
assert set(_SLOTS) == {f.name for f in fields(ChassisParams)}


def read_chassis(follower: mjcf.RootElement) -> ChassisParams:
    """The physical parameters a parsed ``follower.xml`` carries."""
    return ChassisParams(**{name: slot.get(follower) for name, slot in _SLOTS.items()})


def apply_chassis(follower: mjcf.RootElement, physics: ChassisParams) -> None:
    """Write ``physics`` into a parsed ``follower.xml`` (before it is compiled)."""
    for name, slot in _SLOTS.items():
        slot.put(follower, getattr(physics, name))


def parse_follower() -> mjcf.RootElement:
    """``follower.xml`` parsed by dm_control (which needs to learn ``<dcmotor>`` first)."""
    from dm_control import mjcf

    from twin.sim.mjcf_schema import ensure_dcmotor

    ensure_dcmotor()
    return mjcf.from_path(str(FOLLOWER_XML))


@functools.lru_cache(maxsize=1)
def model_chassis() -> ChassisParams:
    """The parameters of ``models/follower/follower.xml`` as it is: the defaults."""
    return read_chassis(parse_follower())


# ---------------------------------------------------------------- TOML

def chassis_from_dict(table: Any) -> ChassisParams:
    """The model's parameters with the ``[twin]`` table's values replaced; errors name ``twin.<field>``."""
    return replace_from_table(model_chassis(), TABLE, table)


def file_chassis(file: Optional[ParamsFile]) -> Optional[ChassisParams]:
    """The ``[twin]`` table of a params file read once, on top of the model's values; None without a file
    or without a ``[twin]`` table (the model's physics).

    Raises ``ValueError`` naming the file and the entry (``params.toml: twin.tyre_friction: must be in (0, 10]``).
    """
    return None if file is None or not file.has(TABLE) else file.owned(TABLE, chassis_from_dict)


def load_chassis(path: str | Path) -> ChassisParams:
    """Read the ``[twin]`` table of a params file (the model's values without one)."""
    return file_chassis(read_params_file(path)) or model_chassis()


def params_text(params: Params, physics: Optional[ChassisParams], header: Optional[str] = None) -> str:
    """A complete params file: every controller table on ``paper`` (``dumps_params``), then ``[twin]``
    (left out when ``physics`` is None)."""
    tables = {**params_to_dict(params), **({} if physics is None else {TABLE: dataclasses.asdict(physics)})}
    return dumps_tables(tables, header, top={"preset": BASE_PRESET})
