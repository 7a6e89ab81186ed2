"""Pure conversions: sensor readings and truth (SI) -> MAVLink HIL message fields.

Each function returns a dict keyed by the field names of pymavlink's ``common``
dialect (MAVLink 2), ready for ``mav.<message>_send(**fields)``. No sockets here.
Units on the wire: HIL_SENSOR m/s^2, rad/s, gauss, hPa, deg C; HIL_GPS degE7, mm,
cm/s, cdeg, eph/epv in cm (PX4 reads them as centimetres); HIL_STATE_QUATERNION
degE7, mm, cm/s, mG.
"""

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntFlag
from typing import Any

from sitl.constants import ISA_SEA_LEVEL_DENSITY_KGPM3
from sitl.sensors import (
    AccelReading,
    AirspeedReading,
    BaroReading,
    GpsReading,
    GyroReading,
    MagReading,
    Reading,
)
from sitl.truth import Truth

UNKNOWN_U16 = 65535  # MAVLink's "unknown" for eph, epv, vel, cog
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
    """The last value of each HIL_SENSOR group (SI), and which were fresh this step."""

    accel_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mag_gauss: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pressure_pa: float = 0.0
    temperature_k: float = KELVIN_OFFSET
    diff_pressure_pa: float = 0.0
    fresh: HilSensorFields = NO_FIELDS

    def update(self, readings: Iterable[Reading]) -> None:
        """Take one step's readings; ``fresh`` names the groups they refreshed."""
        fresh = 0
        for r in readings:
            if isinstance(r, AccelReading):
                self.accel_mps2 = r.specific_force_body_mps2
                fresh |= _ACCEL
            elif isinstance(r, GyroReading):
                self.gyro_radps = r.angular_rate_body_radps
                fresh |= _GYRO
            elif isinstance(r, MagReading):
                self.mag_gauss = r.field_body_gauss
                fresh |= _MAG
            elif isinstance(r, BaroReading):
                self.pressure_pa, self.temperature_k = r.pressure_pa, r.temperature_k
                fresh |= _BARO
            elif isinstance(r, AirspeedReading):
                self.diff_pressure_pa = r.differential_pressure_pa
                fresh |= _DIFF_PRESS
        flags = _FLAGS.get(fresh)
        if flags is None:
            flags = _FLAGS[fresh] = HilSensorFields(fresh)
        self.fresh = flags


def time_usec(time_s: float) -> int:
    """Simulated time [s] -> MAVLink time_usec [us]."""
    return round(time_s * 1e6)


def hil_sensor(time_s: float, latch: SensorLatch) -> dict[str, Any]:
    """HIL_SENSOR fields at simulated ``time_s`` [s]; only fresh groups are flagged."""
    ax, ay, az = latch.accel_mps2
    gx, gy, gz = latch.gyro_radps
    mx, my, mz = latch.mag_gauss
    return {
        "time_usec": round(time_s * 1e6),  # (time_usec inline: one call less a step)
        "xacc": ax,
        "yacc": ay,
        "zacc": az,
        "xgyro": gx,
        "ygyro": gy,
        "zgyro": gz,
        "xmag": mx,
        "ymag": my,
        "zmag": mz,
        "abs_pressure": latch.pressure_pa / PA_PER_HPA,
        "diff_pressure": latch.diff_pressure_pa / PA_PER_HPA,
        "pressure_alt": 0.0,  # ignored by PX4, which computes it from abs_pressure
        "temperature": latch.temperature_k - KELVIN_OFFSET,
        "fields_updated": int(latch.fresh),
        "id": 0,
    }


def _u16_or_unknown(value: float | None) -> int:
    if value is None or not 0.0 <= value < math.inf:  # (NaN, inf and negatives: unknown)
        return UNKNOWN_U16
    n = round(value)
    return n if n < UNKNOWN_U16 else UNKNOWN_U16 - 1


def _i16(value: float) -> int:
    n = round(value)
    return -32768 if n < -32768 else (32767 if n > 32767 else n)


def hil_gps(time_s: float, gps: GpsReading) -> dict[str, Any]:
    """HIL_GPS fields of one GPS reading sent at simulated ``time_s`` [s]."""
    vn, ve, vd = gps.velocity_ned_mps
    cog = gps.course_over_ground_deg
    return {
        "time_usec": time_usec(time_s),
        "fix_type": int(gps.fix_type),
        "lat": round(gps.lat_deg * 1e7),
        "lon": round(gps.lon_deg * 1e7),
        "alt": round(gps.alt_msl_m * 1000.0),
        "eph": _u16_or_unknown(gps.eph_m * 100.0),
        "epv": _u16_or_unknown(gps.epv_m * 100.0),
        "vel": _u16_or_unknown(gps.ground_speed_mps * 100.0),
        "vn": _i16(vn * 100.0),
        "ve": _i16(ve * 100.0),
        "vd": _i16(vd * 100.0),
        "cog": UNKNOWN_U16 if cog is None else round(cog % 360.0 * 100.0) % 36000,
        "satellites_visible": min(gps.satellites_visible, 255),
        "id": 0,
        "yaw": 0,  # 0: no GPS yaw
    }


def hil_state_quaternion(truth: Truth) -> dict[str, Any]:
    """HIL_STATE_QUATERNION fields: the ground truth, in MAVLink units."""
    vn, ve, vd = truth.velocity_ned_mps
    fx, fy, fz = truth.specific_force_body_mps2
    p, q, r = truth.angular_rate_body_radps
    tas = truth.true_airspeed_mps
    # equivalent airspeed stands in for the indicated one (no instrument error)
    eas = tas * math.sqrt(truth.air_density_kgpm3 / ISA_SEA_LEVEL_DENSITY_KGPM3)
    return {
        "time_usec": round(truth.time_s * 1e6),
        "attitude_quaternion": list(truth.quaternion),
        "rollspeed": p,
        "pitchspeed": q,
        "yawspeed": r,
        "lat": round(truth.lat_deg * 1e7),
        "lon": round(truth.lon_deg * 1e7),
        "alt": round(truth.alt_msl_m * 1000.0),
        "vx": _i16(vn * 100.0),
        "vy": _i16(ve * 100.0),
        "vz": _i16(vd * 100.0),
        "ind_airspeed": _u16_or_unknown(eas * 100.0),
        "true_airspeed": _u16_or_unknown(tas * 100.0),
        "xacc": _i16(fx * MILLI_G_PER_MPS2),
        "yacc": _i16(fy * MILLI_G_PER_MPS2),
        "zacc": _i16(fz * MILLI_G_PER_MPS2),
    }
