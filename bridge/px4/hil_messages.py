"""Pure conversions: sensor readings and truth (SI) -> MAVLink HIL message fields.

Each message comes two ways: ``<message>_values`` gives a tuple of its values in
the order of ``<MESSAGE>_ORDER`` (what bridge.px4.hil_codec.Encoder frames every step,
no dict built), ``<message>`` the same values as a dict keyed by the field names of
the ``common`` messages (MAVLink 2), ready for ``mav.<message>_send(**fields)``.
No sockets here.
Units on the wire: HIL_SENSOR m/s^2, rad/s, gauss, hPa, deg C; HIL_GPS degE7, mm,
cm/s, cdeg, eph/epv in cm (PX4 reads them as centimetres); HIL_STATE_QUATERNION
degE7, mm, cm/s, mG.
"""

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntFlag
from typing import Any

from bridge.mavlink.units import UINT16_UNKNOWN, int16, uint16_or_unknown
from sitl.constants import ISA_SEA_LEVEL_DENSITY_KGPM3
from sitl.model.truth import Truth
from sitl.sensors import (
    AccelReading,
    AirspeedReading,
    BaroReading,
    GpsReading,
    GyroReading,
    MagReading,
    Reading,
)

UNKNOWN_U16 = UINT16_UNKNOWN  # MAVLink's "unknown" for eph, epv, vel, cog
KELVIN_OFFSET = 273.15
STANDARD_GRAVITY_MPS2 = 9.80665  # for milli-g
PA_PER_HPA = 100.0
MILLI_G_PER_MPS2 = 1000.0 / STANDARD_GRAVITY_MPS2


class HilSensorFields(IntFlag):
    """HIL_SENSOR.fields_updated: PX4 uses a group only when all its bits are set."""

    ACCEL = 0x7
    GYRO = 0x38
    MAG = 0x1C0
    BARO = 0x1A00  # abs_pressure, pressure_alt, temperature (bits 9, 11, 12)
    DIFF_PRESS = 0x400
    RESET = 1 << 31  # the simulator was reset


NO_FIELDS = HilSensorFields(0)
# The group bits as plain integers (IntFlag arithmetic builds enum members: slow)
_ACCEL, _GYRO, _MAG = (
    int(HilSensorFields.ACCEL),
    int(HilSensorFields.GYRO),
    int(HilSensorFields.MAG),
)
_BARO, _DIFF_PRESS = int(HilSensorFields.BARO), int(HilSensorFields.DIFF_PRESS)
_FLAGS: dict[int, HilSensorFields] = {}  # every combination seen, built once


@dataclass
class SensorLatch:
    """The last value of each HIL_SENSOR group (SI), and which were fresh this step.

    ``gps`` holds the GPS readings of the last update (HIL_GPS goes out with each).
    """

    accel_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mag_gauss: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pressure_pa: float = 0.0
    temperature_k: float = KELVIN_OFFSET
    diff_pressure_pa: float = 0.0
    fresh: HilSensorFields = NO_FIELDS
    fresh_bits: int = 0  # ``fresh`` as a plain integer
    gps: tuple[GpsReading, ...] = ()

    def update(self, readings: Iterable[Reading]) -> None:
        """Take one step's readings; ``fresh`` names the groups they refreshed."""
        fresh = 0
        gps: tuple[GpsReading, ...] = ()
        for r in readings:
            # (identity tests of the type: cheaper than isinstance; subclasses below)
            if type(r) is AccelReading:
                self.accel_mps2 = r.specific_force_body_mps2
                fresh |= _ACCEL
            elif type(r) is GyroReading:
                self.gyro_radps = r.angular_rate_body_radps
                fresh |= _GYRO
            elif type(r) is MagReading:
                self.mag_gauss = r.field_body_gauss
                fresh |= _MAG
            elif type(r) is BaroReading:
                self.pressure_pa = r.pressure_pa
                self.temperature_k = r.temperature_k
                fresh |= _BARO
            elif type(r) is AirspeedReading:
                self.diff_pressure_pa = r.differential_pressure_pa
                fresh |= _DIFF_PRESS
            elif type(r) is GpsReading:
                gps += (r,)
            else:
                fresh |= self._subclassed(r)
        self.gps = gps
        self.fresh_bits = fresh
        flags = _FLAGS.get(fresh)
        if flags is None:
            flags = _FLAGS[fresh] = HilSensorFields(fresh)
        self.fresh = flags

    def _subclassed(self, r: Reading) -> int:
        """A reading of a subclass of the reading types (none in the sensor suite)."""
        if isinstance(r, AccelReading):
            self.accel_mps2 = r.specific_force_body_mps2
            return _ACCEL
        if isinstance(r, GyroReading):
            self.gyro_radps = r.angular_rate_body_radps
            return _GYRO
        if isinstance(r, MagReading):
            self.mag_gauss = r.field_body_gauss
            return _MAG
        if isinstance(r, BaroReading):
            self.pressure_pa, self.temperature_k = r.pressure_pa, r.temperature_k
            return _BARO
        if isinstance(r, AirspeedReading):
            self.diff_pressure_pa = r.differential_pressure_pa
            return _DIFF_PRESS
        if isinstance(r, GpsReading):
            self.gps += (r,)
        return 0


def time_usec(time_s: float) -> int:
    """Simulated time [s] -> MAVLink time_usec [us]."""
    return round(time_s * 1e6)


# Each message comes as a tuple of values in the order of its *_ORDER names (an array
# field stands for its elements, in place), which bridge.px4.hil_codec.Encoder packs
# without building a dict; the dict functions give the same values by name.
HIL_SENSOR_ORDER = (
    "time_usec",
    "xacc",
    "yacc",
    "zacc",
    "xgyro",
    "ygyro",
    "zgyro",
    "xmag",
    "ymag",
    "zmag",
    "abs_pressure",
    "diff_pressure",
    "pressure_alt",
    "temperature",
    "fields_updated",
    "id",
)


def hil_sensor_values(time_s: float, latch: SensorLatch) -> tuple[Any, ...]:
    """HIL_SENSOR at simulated ``time_s`` [s] in HIL_SENSOR_ORDER; only fresh groups flagged."""
    return (
        round(time_s * 1e6),  # (time_usec inline: one call less a step)
        *latch.accel_mps2,
        *latch.gyro_radps,
        *latch.mag_gauss,
        latch.pressure_pa / PA_PER_HPA,
        latch.diff_pressure_pa / PA_PER_HPA,
        0.0,  # pressure_alt: ignored by PX4, which computes it from abs_pressure
        latch.temperature_k - KELVIN_OFFSET,
        latch.fresh_bits,
        0,  # id
    )


def hil_sensor(time_s: float, latch: SensorLatch) -> dict[str, Any]:
    """HIL_SENSOR fields at simulated ``time_s`` [s]; only fresh groups are flagged."""
    return dict(zip(HIL_SENSOR_ORDER, hil_sensor_values(time_s, latch), strict=True))


HIL_GPS_ORDER = (
    "time_usec",
    "fix_type",
    "lat",
    "lon",
    "alt",
    "eph",
    "epv",
    "vel",
    "vn",
    "ve",
    "vd",
    "cog",
    "satellites_visible",
    "id",
    "yaw",
)


def hil_gps_values(time_s: float, gps: GpsReading) -> tuple[Any, ...]:
    """HIL_GPS of one GPS reading sent at simulated ``time_s`` [s], in HIL_GPS_ORDER."""
    vn, ve, vd = gps.velocity_ned_mps
    cog = gps.course_over_ground_deg
    return (
        time_usec(time_s),
        int(gps.fix_type),
        round(gps.lat_deg * 1e7),
        round(gps.lon_deg * 1e7),
        round(gps.alt_msl_m * 1000.0),
        uint16_or_unknown(gps.eph_m * 100.0),
        uint16_or_unknown(gps.epv_m * 100.0),
        uint16_or_unknown(gps.ground_speed_mps * 100.0),
        int16(vn * 100.0),
        int16(ve * 100.0),
        int16(vd * 100.0),
        UNKNOWN_U16 if cog is None else round(cog % 360.0 * 100.0) % 36000,
        min(gps.satellites_visible, 255),
        0,  # id
        0,  # yaw: 0, no GPS yaw
    )


def hil_gps(time_s: float, gps: GpsReading) -> dict[str, Any]:
    """HIL_GPS fields of one GPS reading sent at simulated ``time_s`` [s]."""
    return dict(zip(HIL_GPS_ORDER, hil_gps_values(time_s, gps), strict=True))


QUATERNION_LENGTH = 4  # attitude_quaternion: w, x, y, z
HIL_STATE_QUATERNION_ORDER = (
    "time_usec",
    "attitude_quaternion",  # 4 values
    "rollspeed",
    "pitchspeed",
    "yawspeed",
    "lat",
    "lon",
    "alt",
    "vx",
    "vy",
    "vz",
    "ind_airspeed",
    "true_airspeed",
    "xacc",
    "yacc",
    "zacc",
)


def hil_state_quaternion_values(truth: Truth) -> tuple[Any, ...]:
    """HIL_STATE_QUATERNION (the ground truth in MAVLink units) in its *_ORDER."""
    vn, ve, vd = truth.velocity_ned_mps
    fx, fy, fz = truth.specific_force_body_mps2
    tas = truth.true_airspeed_mps
    # equivalent airspeed stands in for the indicated one (no instrument error)
    eas = tas * math.sqrt(truth.air_density_kgpm3 / ISA_SEA_LEVEL_DENSITY_KGPM3)
    return (
        round(truth.time_s * 1e6),
        *truth.quaternion,
        *truth.angular_rate_body_radps,
        round(truth.lat_deg * 1e7),
        round(truth.lon_deg * 1e7),
        round(truth.alt_msl_m * 1000.0),
        int16(vn * 100.0),
        int16(ve * 100.0),
        int16(vd * 100.0),
        uint16_or_unknown(eas * 100.0),
        uint16_or_unknown(tas * 100.0),
        int16(fx * MILLI_G_PER_MPS2),
        int16(fy * MILLI_G_PER_MPS2),
        int16(fz * MILLI_G_PER_MPS2),
    )


def hil_state_quaternion(truth: Truth) -> dict[str, Any]:
    """HIL_STATE_QUATERNION fields: the ground truth, in MAVLink units."""
    values = hil_state_quaternion_values(truth)
    n = 1 + QUATERNION_LENGTH
    return {
        "time_usec": values[0],
        "attitude_quaternion": list(values[1:n]),
        **dict(zip(HIL_STATE_QUATERNION_ORDER[2:], values[n:], strict=True)),
    }
