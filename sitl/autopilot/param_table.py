"""The built-in autopilot's parameters by name: ArduPlane's names, units and scales.

A ground station sees each ``AutopilotParams`` field as one named parameter (16
characters at most, ArduPlane's name where ArduPlane has one) in ArduPlane's unit:
``LIM_ROLL_CD`` is the bank limit in centidegrees, ``TRIM_ARSPD_CM`` the cruise
airspeed in cm/s, ``THR_MAX`` a percentage. ``ParamSpec.scale`` converts: wire value
= SI value x scale. Fields without an ArduPlane counterpart keep ArduPlane's style
(``TKOFF_PTCH_RATE``, ``LAND_BRAKE_DELAY``).

The ``SIM_*`` parameters are failure injection and weather, as in ArduPilot's SITL:
setting one gives the ``ScheduledFault`` (sitl.sim.faults) or the wind the world takes.

Pure: no MAVLink, no sockets. ``ParamTable.set`` checks the range and the
AutopilotParams' own validation and raises ``ValueError`` naming what is wrong; the
table is unchanged then.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

from sitl.autopilot.params import AutopilotParams
from sitl.environment.wind import (
    WIND_FROM_MAX_DEG,
    WIND_FROM_MIN_DEG,
    WIND_SPEED_MAX_MPS,
    WIND_SPEED_MIN_MPS,
)
from sitl.sim.faults import ScheduledFault

CDEG_PER_RAD = 100.0 * 180.0 / math.pi  # centidegrees per radian (ArduPlane *_CD)
DEG_PER_RAD = 180.0 / math.pi
PERCENT = 100.0  # ArduPlane's THR_* are percentages of full throttle
CM_PER_M = 100.0  # *_CM
MAX_NAME_LENGTH = 16  # PARAM_VALUE.param_id: char[16]
RTL_ALT_HOLD_CM = -1.0  # ALT_HOLD_RTL = -1: hold the altitude RTL was entered at


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name, the field it stands for, its unit and range (wire units).

    ``field`` is an ``AutopilotParams`` field, or None for a ``SIM_*`` parameter.
    """

    name: str
    field: str | None
    scale: float  # wire value = SI value * scale
    minimum: float
    maximum: float
    unit: str
    doc: str
    integer: bool = False


def _p(
    name: str,
    field: str | None,
    scale: float,
    minimum: float,
    maximum: float,
    unit: str,
    doc: str,
    integer: bool = False,
) -> ParamSpec:
    return ParamSpec(name, field, scale, minimum, maximum, unit, doc, integer)


# The autopilot's fields, grouped as in sitl/autopilot/params.py. Ranges are wide
# enough for any Cessna-sized tuning; AutopilotParams' own checks come on top.
AUTOPILOT_SPECS: tuple[ParamSpec, ...] = (
    _p("RLL2SRV_P", "roll_kp", 1.0, 0.0, 20.0, "1/rad", "aileron per rad of bank error"),
    _p("RLL2SRV_I", "roll_ki", 1.0, 0.0, 10.0, "1/(rad s)", "aileron per rad*s of bank error"),
    _p("RLL2SRV_D", "roll_kd", 1.0, 0.0, 10.0, "s/rad", "aileron per rad/s of roll rate"),
    _p("RLL2SRV_IMAX", "roll_integrator_max", 1.0, 0.0, 1.0, "", "roll integrator limit"),
    _p("PTCH2SRV_P", "pitch_kp", 1.0, 0.0, 20.0, "1/rad", "elevator per rad of pitch error"),
    _p("PTCH2SRV_I", "pitch_ki", 1.0, 0.0, 10.0, "1/(rad s)", "elevator per rad*s of error"),
    _p("PTCH2SRV_D", "pitch_kd", 1.0, 0.0, 10.0, "s/rad", "elevator per rad/s of pitch rate"),
    _p("PTCH2SRV_IMAX", "pitch_integrator_max", 1.0, 0.0, 1.0, "", "pitch integrator limit"),
    _p("PTCH2SRV_RLL", "pitch_turn_ff", 1.0, 0.0, 5.0, "", "elevator per extra load factor"),
    _p("TRIM_ELEVATOR", "trim_elevator", 1.0, -1.0, 1.0, "", "elevator of level cruise"),
    _p("YAW2SRV_DAMP", "yaw_damper_kd", 1.0, 0.0, 10.0, "s/rad", "yaw damper gain"),
    _p("YAW2SRV_RLL", "rudder_aileron_ff", 1.0, -2.0, 2.0, "", "rudder per unit aileron"),
    _p("LIM_ROLL_CD", "max_bank_rad", CDEG_PER_RAD, 500.0, 7900.0, "cdeg", "bank limit"),
    _p("LIM_PITCH_MAX", "pitch_max_rad", CDEG_PER_RAD, 100.0, 9000.0, "cdeg", "pitch up limit"),
    _p("LIM_PITCH_MIN", "pitch_min_rad", CDEG_PER_RAD, -9000.0, -100.0, "cdeg", "pitch down"),
    _p("THR_MIN", "throttle_min", PERCENT, 0.0, 100.0, "%", "minimum throttle"),
    _p("THR_MAX", "throttle_max", PERCENT, 0.0, 100.0, "%", "maximum throttle"),
    _p("TRIM_THROTTLE", "trim_throttle", PERCENT, 0.0, 100.0, "%", "throttle of level cruise"),
    _p("TECS_TIME_CONST", "tecs_height_time_constant_s", 1.0, 1.0, 20.0, "s", "height loop"),
    _p("TECS_SPD_TCONST", "tecs_speed_time_constant_s", 1.0, 1.0, 20.0, "s", "speed loop"),
    _p("TECS_CLMB_MAX", "tecs_max_climb_rate_mps", 1.0, 0.1, 20.0, "m/s", "maximum climb rate"),
    _p("TECS_SINK_MAX", "tecs_max_sink_rate_mps", 1.0, 0.1, 20.0, "m/s", "maximum sink rate"),
    _p("TECS_ACC_MAX", "tecs_max_accel_mps2", 1.0, 0.1, 10.0, "m/s/s", "airspeed rate limit"),
    _p("TECS_SPDWEIGHT", "tecs_speed_weight", 1.0, 0.0, 2.0, "", "0 height .. 2 speed"),
    _p("TECS_THR_FF", "tecs_throttle_ff", 1.0, 0.0, 1.0, "kg/W", "throttle per energy rate"),
    _p("TECS_THR_P", "tecs_throttle_kp", 1.0, 0.0, 1.0, "kg/W", "throttle per rate error"),
    _p("TECS_THR_I", "tecs_throttle_ki", 1.0, 0.0, 1.0, "kg/J", "throttle integrator"),
    _p("TECS_RLL2THR", "tecs_turn_throttle_ff", 1.0, 0.0, 5.0, "", "throttle in turns"),
    _p("TECS_PTCH_DAMP", "tecs_pitch_damping", 1.0, 0.0, 5.0, "", "pitch loop damping"),
    _p("TECS_INTEG_GAIN", "tecs_pitch_ki", 1.0, 0.0, 5.0, "1/s", "pitch loop integrator"),
    _p("TECS_SPD_OMEGA", "tecs_speed_filter_radps", 1.0, 0.1, 10.0, "rad/s", "speed filter"),
    _p("NAVL1_PERIOD", "l1_period_s", 1.0, 1.0, 60.0, "s", "L1 period"),
    _p("NAVL1_DAMPING", "l1_damping", 1.0, 0.3, 2.0, "", "L1 damping"),
    _p("TRIM_ARSPD_CM", "cruise_airspeed_mps", CM_PER_M, 500.0, 20000.0, "cm/s", "cruise TAS"),
    _p("ARSPD_FBW_MIN", "min_airspeed_mps", 1.0, 5.0, 200.0, "m/s", "minimum airspeed"),
    _p("ARSPD_FBW_MAX", "max_airspeed_mps", 1.0, 5.0, 200.0, "m/s", "maximum airspeed"),
    _p("WP_RADIUS", "acceptance_radius_m", 1.0, 1.0, 5000.0, "m", "waypoint acceptance radius"),
    _p("WP_LOITER_RAD", "loiter_radius_m", 1.0, 10.0, 10000.0, "m", "loiter radius"),
    _p("ALT_HOLD_RTL", "rtl_alt_rel_m", CM_PER_M, -1.0, 1.0e6, "cm", "RTL alt; -1 hold"),
    _p("TKOFF_GEAR_HGT", "gear_height_m", 1.0, 0.0, 10.0, "m", "CG above ground at rest"),
    _p("TKOFF_ROTATE_SPD", "takeoff_rotate_cas_mps", 1.0, 5.0, 100.0, "m/s", "rotate CAS"),
    _p("TKOFF_LVL_PITCH", "takeoff_pitch_rad", DEG_PER_RAD, 0.1, 45.0, "deg", "climb pitch"),
    _p("TKOFF_PTCH_RATE", "takeoff_pitch_rate_radps", DEG_PER_RAD, 0.1, 30.0, "deg/s", "rotate"),
    _p("TKOFF_ELEV", "takeoff_roll_elevator", 1.0, -1.0, 1.0, "", "elevator on the roll"),
    _p("TKOFF_LIM_ROLL", "takeoff_max_bank_rad", DEG_PER_RAD, 0.1, 79.0, "deg", "climb bank"),
    _p("TKOFF_MIN_SPD", "takeoff_min_cas_mps", 1.0, 5.0, 100.0, "m/s", "climb CAS floor"),
    _p("STEER2SRV_P", "ground_steer_kp", 1.0, 0.0, 20.0, "1/rad", "rudder per heading error"),
    _p("STEER2SRV_D", "ground_steer_kd", 1.0, 0.0, 20.0, "s/rad", "rudder per yaw rate"),
    _p("STEER_LOOKAHEAD", "ground_lookahead_m", 1.0, 1.0, 500.0, "m", "runway line lookahead"),
    _p("LAND_SLOPE_DEG", "land_glide_slope_rad", DEG_PER_RAD, 0.5, 14.9, "deg", "glide slope"),
    _p("TECS_LAND_ARSPD", "land_approach_cas_mps", 1.0, 5.0, 100.0, "m/s", "approach CAS"),
    _p("LAND_FLARE_ALT", "land_flare_height_m", 1.0, 0.5, 50.0, "m", "flare height"),
    _p("TECS_LAND_SINK", "land_flare_sink_mps", 1.0, 0.05, 5.0, "m/s", "flare sink rate"),
    _p("LAND_FLR_PTCH_CD", "land_flare_pitch_max_rad", CDEG_PER_RAD, 10.0, 4500.0, "cdeg", "flare"),
    _p("LEVEL_ROLL_LIMIT", "land_max_bank_rad", DEG_PER_RAD, 0.1, 79.0, "deg", "low bank limit"),
    _p("LAND_TD_HGT", "land_touchdown_height_m", 1.0, 0.01, 5.0, "m", "touchdown wheel height"),
    _p("LAND_BRAKE", "land_brake", 1.0, 0.0, 1.0, "", "wheel brakes in the rollout"),
    _p("LAND_BRAKE_DELAY", "land_brake_delay_s", 1.0, 0.0, 30.0, "s", "brakes after touchdown"),
    _p("LAND_STOP_SPD", "land_stopped_speed_mps", 1.0, 0.01, 10.0, "m/s", "rollout done"),
    _p("FS_GCS_ENABL", "fs_gcs_enable", 1.0, 0.0, 1.0, "", "GCS loss: 0 go on, 1 RTL", True),
    _p("FS_LONG_TIMEOUT", "fs_gcs_timeout_s", 1.0, 1.0, 300.0, "s", "GCS silence to failsafe"),
    _p("FENCE_ALT_MIN", "min_alt_rel_m", 1.0, 0.0, 10000.0, "m", "altitude floor; 0 off"),
    _p("FENCE_MARGIN", "min_alt_margin_m", 1.0, 0.0, 1000.0, "m", "climb above the floor"),
    _p("FENCE_RADIUS", "fence_radius_m", 1.0, 0.0, 100000.0, "m", "fence circle; 0 off"),
    # SCHED_LOOP_RATE: read when the flight starts (ArduPlane: @RebootRequired)
    _p("SCHED_LOOP_RATE", "loop_rate_hz", 1.0, 1.0, 400.0, "Hz", "attitude/TECS rate", True),
    _p("SCHED_NAV_RATE", "nav_rate_hz", 1.0, 1.0, 50.0, "Hz", "navigation rate", True),
)

# Failure injection and weather (ArduPilot SITL's SIM_* names): no AutopilotParams field.
SIM_GPS_DISABLE = "SIM_GPS_DISABLE"
SIM_ENGINE_FAIL = "SIM_ENGINE_FAIL"
SIM_WIND_SPD = "SIM_WIND_SPD"
SIM_WIND_DIR = "SIM_WIND_DIR"
SIM_ARSPD_FAIL = "SIM_ARSPD_FAIL"
SIM_BARO_DISABLE = "SIM_BARO_DISABLE"
SIM_MAG_FAIL = "SIM_MAG_FAIL"
SIM_SPECS: tuple[ParamSpec, ...] = (
    _p(SIM_GPS_DISABLE, None, 1.0, 0.0, 1.0, "", "1: the GPS loses its fix", True),
    _p(SIM_ENGINE_FAIL, None, 1.0, 0.0, 1.0, "", "1: the engine stops", True),
    _p(SIM_WIND_SPD, None, 1.0, WIND_SPEED_MIN_MPS, WIND_SPEED_MAX_MPS, "m/s", "steady wind"),
    _p(SIM_WIND_DIR, None, 1.0, WIND_FROM_MIN_DEG, WIND_FROM_MAX_DEG, "deg", "wind from (true)"),
    _p(SIM_ARSPD_FAIL, None, 1.0, 0.0, 1.0, "", "1: the airspeed sensor sticks", True),
    _p(SIM_BARO_DISABLE, None, 1.0, 0.0, 1.0, "", "1: the barometer sticks", True),
    _p(SIM_MAG_FAIL, None, 1.0, 0.0, 1.0, "", "1: the magnetometer sticks", True),
)
# A SIM_* switch: (fault when set to 1, fault when set back to 0).
SIM_SWITCHES = {
    SIM_GPS_DISABLE: ("gps-loss", "gps-restore"),
    SIM_ENGINE_FAIL: ("engine", "engine-restore"),
    SIM_ARSPD_FAIL: ("airspeed-stuck", "airspeed-restore"),
    SIM_BARO_DISABLE: ("baro-stuck", "baro-restore"),
    SIM_MAG_FAIL: ("mag-stuck", "mag-restore"),
}


@dataclass(frozen=True)
class SetResult:
    """What a PARAM_SET changes: new params, faults to inject, a new wind (speed, from)."""

    params: AutopilotParams | None = None
    faults: tuple[ScheduledFault, ...] = ()
    wind: tuple[float, float] | None = None  # [m/s], [deg true, from]


class ParamTable:
    """The parameters of one vehicle: names in a fixed order, values in wire units.

    The order and the count never change while the table lives (PARAM_VALUE carries
    the index and the count). Specs whose field the given ``AutopilotParams`` lacks
    are left out; ``unmapped_fields`` lists the fields that have no parameter.
    """

    def __init__(
        self,
        params: AutopilotParams,
        wind: tuple[float, float] = (0.0, 0.0),
        specs: Sequence[ParamSpec] = AUTOPILOT_SPECS + SIM_SPECS,
    ) -> None:
        """The table over ``params``, with the SIM_* state starting at ``wind``, all off."""
        names = {f.name for f in fields(AutopilotParams)}
        self.specs = tuple(s for s in specs if s.field is None or s.field in names)
        for spec in self.specs:
            if len(spec.name) > MAX_NAME_LENGTH:
                raise ValueError(f"parameter name {spec.name!r} longer than {MAX_NAME_LENGTH}")
        self._index = {s.name: i for i, s in enumerate(self.specs)}
        if len(self._index) != len(self.specs):
            raise ValueError("duplicate parameter names")
        self.params = params
        self.sim: dict[str, float] = {s.name: 0.0 for s in self.specs if s.field is None}
        self.sim[SIM_WIND_SPD], self.sim[SIM_WIND_DIR] = wind

    @property
    def unmapped_fields(self) -> tuple[str, ...]:
        """AutopilotParams fields that no parameter stands for (besides the profile)."""
        mapped = {s.field for s in self.specs}
        return tuple(
            f.name for f in fields(AutopilotParams) if f.name not in mapped and f.name != "profile"
        )

    def __len__(self) -> int:
        """The number of parameters."""
        return len(self.specs)

    def index(self, name: str) -> int:
        """The index of ``name``; KeyError naming it if unknown."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no parameter {name!r}") from None

    def value(self, name: str) -> float:
        """The value of ``name`` in its wire unit."""
        spec = self.specs[self.index(name)]
        if spec.field is None:
            return self.sim[name]
        si = getattr(self.params, spec.field)
        if si is None:  # (ALT_HOLD_RTL: hold the current altitude)
            return RTL_ALT_HOLD_CM
        return float(si) * spec.scale

    def items(self) -> list[tuple[str, float]]:
        """Every (name, wire value) in index order."""
        return [(s.name, self.value(s.name)) for s in self.specs]

    def set(self, name: str, value: float) -> SetResult:
        """Set ``name`` to ``value`` (wire unit); ValueError naming the reason, nothing changed."""
        spec = self.specs[self.index(name)]
        if not math.isfinite(value):
            raise ValueError(f"{name}: {value} is not a finite number")
        if not spec.minimum <= value <= spec.maximum:
            raise ValueError(
                f"{name}: {value:g} outside [{spec.minimum:g}, {spec.maximum:g}] {spec.unit}"
            )
        if spec.integer and value != round(value):
            raise ValueError(f"{name}: {value:g} is not a whole number")
        if spec.field is None:
            return self._set_sim(spec, value)
        si: float | int | None
        if spec.field == "rtl_alt_rel_m" and value < 0.0:
            if value != RTL_ALT_HOLD_CM:
                raise ValueError(f"{name}: -1 (hold) or an altitude >= 0 cm, not {value:g}")
            si = None
        elif spec.integer:
            si = round(value)
        else:
            si = value / spec.scale
        try:
            changes: dict[str, Any] = {spec.field: si}
            params = replace(self.params, **changes)
        except ValueError as exc:
            raise ValueError(f"{name}: {value:g} refused: {exc}") from None
        self.params = params
        return SetResult(params=params)

    def _set_sim(self, spec: ParamSpec, value: float) -> SetResult:
        name = spec.name
        old = self.sim[name]
        self.sim[name] = value
        if name in (SIM_WIND_SPD, SIM_WIND_DIR):
            return SetResult(wind=(self.sim[SIM_WIND_SPD], self.sim[SIM_WIND_DIR]))
        if value == old:
            return SetResult()
        on, off = SIM_SWITCHES[name]
        return SetResult(faults=(ScheduledFault(on if value else off, 0.0),))
