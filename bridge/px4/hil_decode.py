"""Pure conversions: MAVLink HIL messages -> sensor readings and truth (SI).

The exact inverse of ``bridge.px4.hil_messages``: what PX4's side of the simulator link
reads, decoded into the types the built-in autopilot's estimator takes
(``sitl.sensors`` readings) and a ground-truth record (``HilState``). Each function
takes a decoded pymavlink message (any object with the message's field names) and
returns frozen values in SI units; no sockets here.

What the wire loses (so what a round trip keeps): HIL_SENSOR carries float32 (a
relative error under 6e-8); HIL_GPS lat/lon in degE7 (1.1 cm), altitude in mm,
velocities in cm/s, eph/epv in cm, course in cdeg, and no speed accuracy (NaN);
HIL_STATE_QUATERNION float32 attitude and rates, degE7, mm, cm/s and milli-g.

``HilFrameReader`` reads the byte stream: the three HIL messages with one struct
unpack each (4x faster than pymavlink's parser), everything else through pymavlink;
the checksum is bridge.px4.hil_codec's ``x25_crc`` (the bridge has one).
"""

import math
import struct
from collections import namedtuple
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.px4.hil_codec import x25_crc
from bridge.px4.hil_messages import (
    KELVIN_OFFSET,
    PA_PER_HPA,
    STANDARD_GRAVITY_MPS2,
    UNKNOWN_U16,
    HilSensorFields,
)
from sitl.sensors import (
    AccelReading,
    AirspeedReading,
    BaroReading,
    GpsFixType,
    GpsReading,
    GyroReading,
    MagReading,
    Reading,
)

US_PER_S = 1e6
DEGE7_PER_DEG = 1e7
MM_PER_M = 1000.0
CM_PER_M = 100.0
CDEG_PER_DEG = 100.0
MILLI_G_PER_MPS2 = 1000.0 / STANDARD_GRAVITY_MPS2


class HilDecodeError(ValueError):
    """A HIL message whose content cannot be a reading (names the field and value)."""


@dataclass(frozen=True, slots=True)
class HilState:
    """HIL_STATE_QUATERNION in SI: the simulator's ground truth at ``time_s`` [s].

    quaternion body FRD -> NED (w, x, y, z); body rates FRD [rad/s]; geodetic lat/lon
    [deg]; altitude MSL [m]; velocity over the ground NED [m/s]; indicated airspeed
    (the simulator sends the equivalent airspeed) and true airspeed [m/s], NaN when
    unknown; specific force, body FRD [m/s^2].
    """

    time_s: float
    quaternion: tuple[float, float, float, float]
    angular_rate_body_radps: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    velocity_ned_mps: tuple[float, float, float]
    indicated_airspeed_mps: float
    true_airspeed_mps: float
    specific_force_body_mps2: tuple[float, float, float]


def time_s(time_usec: int) -> float:
    """MAVLink time_usec [us] -> simulated time [s]."""
    return time_usec / US_PER_S


def _all(fields: int, group: HilSensorFields) -> bool:
    """True when every bit of ``group`` is set (PX4 uses a group only then)."""
    return fields & group == group


def sensor_readings(message: Any) -> list[Reading]:
    """The fresh readings of one HIL_SENSOR, in the sensor suite's order.

    Only the groups whose fields_updated bits are all set are new readings (accel,
    gyro, mag, baro, airspeed: the order of ``sitl.sensors.SensorSuite.sample``);
    the others repeat old values and are left out. Every reading is stamped with the
    message's time_usec. Bit 31 (the simulator was reset) carries no reading.
    """
    t = time_s(message.time_usec)
    fields = int(message.fields_updated)
    readings: list[Reading] = []
    if _all(fields, HilSensorFields.ACCEL):
        readings.append(AccelReading(t, (message.xacc, message.yacc, message.zacc)))
    if _all(fields, HilSensorFields.GYRO):
        readings.append(GyroReading(t, (message.xgyro, message.ygyro, message.zgyro)))
    if _all(fields, HilSensorFields.MAG):
        readings.append(MagReading(t, (message.xmag, message.ymag, message.zmag)))
    if _all(fields, HilSensorFields.BARO):
        readings.append(
            BaroReading(t, message.abs_pressure * PA_PER_HPA, message.temperature + KELVIN_OFFSET)
        )
    if _all(fields, HilSensorFields.DIFF_PRESS):
        readings.append(AirspeedReading(t, message.diff_pressure * PA_PER_HPA))
    return readings


def _u16_or_nan(value: int, scale: float) -> float:
    """A uint16 field with 65535 for unknown -> value / scale, or NaN."""
    return math.nan if value == UNKNOWN_U16 else value / scale


def _fix_type(value: int) -> GpsFixType:
    """HIL_GPS.fix_type (GPS_FIX_TYPE) -> GpsFixType; DGPS and RTK (4..8) count as 3D."""
    return GpsFixType(min(value, GpsFixType.FIX_3D))


def gps_reading(message: Any) -> GpsReading:
    """One HIL_GPS as a GpsReading (SI) stamped with its time_usec.

    eph/epv come in cm (PX4's reading, docs/PROTOCOL.md section 1), 65535 unknown -> NaN;
    vel unknown -> the horizontal speed of vn, ve; cog 65535 -> None. HIL_GPS has no
    speed accuracy: NaN. A fix better than 3D (DGPS, RTK) is read as a 3D fix.
    """
    vn, ve, vd = message.vn / CM_PER_M, message.ve / CM_PER_M, message.vd / CM_PER_M
    ground_speed = _u16_or_nan(message.vel, CM_PER_M)
    if math.isnan(ground_speed):
        ground_speed = math.hypot(vn, ve)
    cog = message.cog
    return GpsReading(
        time_s=time_s(message.time_usec),
        fix_type=_fix_type(int(message.fix_type)),
        satellites_visible=int(message.satellites_visible),
        lat_deg=message.lat / DEGE7_PER_DEG,
        lon_deg=message.lon / DEGE7_PER_DEG,
        alt_msl_m=message.alt / MM_PER_M,
        velocity_ned_mps=(vn, ve, vd),
        ground_speed_mps=ground_speed,
        course_over_ground_deg=None if cog == UNKNOWN_U16 else cog / CDEG_PER_DEG,
        eph_m=_u16_or_nan(message.eph, CM_PER_M),
        epv_m=_u16_or_nan(message.epv, CM_PER_M),
        speed_accuracy_mps=math.nan,
    )


def hil_state(message: Any) -> HilState:
    """One HIL_STATE_QUATERNION as a HilState (SI)."""
    w, x, y, z = (float(c) for c in message.attitude_quaternion)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(norm) and norm > 0.0):
        raise HilDecodeError(
            f"HIL_STATE_QUATERNION.attitude_quaternion {(w, x, y, z)} is not a rotation"
        )
    return HilState(
        time_s=time_s(message.time_usec),
        quaternion=(w / norm, x / norm, y / norm, z / norm),  # float32: renormalised
        angular_rate_body_radps=(message.rollspeed, message.pitchspeed, message.yawspeed),
        lat_deg=message.lat / DEGE7_PER_DEG,
        lon_deg=message.lon / DEGE7_PER_DEG,
        alt_msl_m=message.alt / MM_PER_M,
        velocity_ned_mps=(message.vx / CM_PER_M, message.vy / CM_PER_M, message.vz / CM_PER_M),
        indicated_airspeed_mps=_u16_or_nan(message.ind_airspeed, CM_PER_M),
        true_airspeed_mps=_u16_or_nan(message.true_airspeed, CM_PER_M),
        specific_force_body_mps2=(
            message.xacc / MILLI_G_PER_MPS2,
            message.yacc / MILLI_G_PER_MPS2,
            message.zacc / MILLI_G_PER_MPS2,
        ),
    )


def decode(message: Any) -> Iterator[Reading | HilState]:
    """The readings or the state one HIL message carries (nothing for other messages)."""
    kind = message.get_type()
    if kind == "HIL_SENSOR":
        yield from sensor_readings(message)
    elif kind == "HIL_GPS":
        yield gps_reading(message)
    elif kind == "HIL_STATE_QUATERNION":
        yield hil_state(message)


# --- a fast reader of the simulator's stream -------------------------------------------
#
# pymavlink parses a frame byte by byte in Python and builds several objects per frame:
# 99 us for a HIL_SENSOR and a HIL_STATE_QUATERNION here (a loaded machine), against
# 24 us for this reader; about as much as the autopilot's whole step. The three HIL
# messages come as unsigned MAVLink 2 frames: their payload is one struct unpack.
# Everything else (other messages, signed or MAVLink 1 frames, bytes that are no
# frame, a bad checksum) goes to pymavlink, so the answer is the same as pymavlink's.

MAVLINK2_MAGIC = 0xFD
MAVLINK1_MAGIC = 0xFE
MAVLINK2_HEADER_BYTES = 10  # magic, len, incompat, compat, seq, sysid, compid, msgid x3
MAVLINK1_HEADER_BYTES = 6
CRC_BYTES = 2
SIGNATURE_BYTES = 13  # MAVLink 2 signing: link id, 6-byte timestamp, 6-byte signature
INCOMPAT_SIGNED = 0x01


class _Layout:
    """A message's wire layout, read from pymavlink's class (never copied)."""

    def __init__(self, message_class: Any) -> None:
        self.name: str = message_class.msgname
        self.crc_extra = bytes([message_class.crc_extra])
        self.payload = struct.Struct(message_class.unpacker.format)
        self.arrays = tuple(message_class.array_lengths)
        name = self.name

        def get_type(_: object) -> str:
            return name

        type_name = name.title().replace("_", "") + "Frame"
        base = namedtuple(type_name, message_class.ordered_fieldnames)  # type: ignore[misc]
        self.cls = type(base.__name__, (base,), {"__slots__": (), "get_type": get_type})

    def decode(self, payload: bytes) -> Any:
        """The message of a payload (MAVLink 2's stripped trailing zeros put back)."""
        size = self.payload.size
        if len(payload) < size:
            payload += bytes(size - len(payload))
        values = self.payload.unpack(payload)
        if not any(self.arrays):
            return self.cls(*values)
        grouped: list[Any] = []
        k = 0
        for n in self.arrays:
            if n:
                grouped.append(list(values[k : k + n]))
                k += n
            else:
                grouped.append(values[k])
                k += 1
        return self.cls(*grouped)


_LAYOUTS = {
    c.id: _Layout(c)
    for c in (
        mavlink.MAVLink_hil_sensor_message,
        mavlink.MAVLink_hil_gps_message,
        mavlink.MAVLink_hil_state_quaternion_message,
    )
}


class HilFrameReader:
    """A MAVLink byte stream -> messages, the HIL ones without pymavlink's parser.

    ``read(data)`` returns the messages the bytes complete, in order; HIL_SENSOR,
    HIL_GPS and HIL_STATE_QUATERNION as light tuples with pymavlink's field names and
    ``get_type()``; every other frame or byte as ``mav.parse_buffer`` gives it
    (pymavlink's messages, BAD_DATA). ``pending`` counts the bytes of an unfinished
    frame.
    """

    def __init__(self, mav: Any) -> None:
        """Hand what is not a HIL message to ``mav`` (a pymavlink MAVLink)."""
        self._mav = mav
        self._buffer = bytearray()

    @property
    def pending(self) -> int:
        """Bytes received that no message has used yet."""
        return len(self._buffer) + self._mav.buf_len()

    def _to_pymavlink(self, chunk: bytes) -> list[Any]:
        return list(self._mav.parse_buffer(chunk) or [])

    def read(self, data: bytes) -> list[Any]:
        """The messages ``data`` completes (with what came before it)."""
        buffer = self._buffer
        buffer += data
        out: list[Any] = []
        k, end = 0, len(buffer)
        try:
            while k < end:
                magic = buffer[k]
                if magic == MAVLINK2_MAGIC:
                    if end - k < MAVLINK2_HEADER_BYTES:
                        break
                    length, incompat = buffer[k + 1], buffer[k + 2]
                    size = MAVLINK2_HEADER_BYTES + length + CRC_BYTES
                    if incompat & INCOMPAT_SIGNED:
                        size += SIGNATURE_BYTES
                    if end - k < size:
                        break  # the rest of the frame is still on its way
                    frame = bytes(buffer[k : k + size])
                    k += size
                    msgid = frame[7] | frame[8] << 8 | frame[9] << 16
                    layout = _LAYOUTS.get(msgid)
                    stop = MAVLINK2_HEADER_BYTES + length
                    if (
                        layout is not None
                        and incompat == 0
                        and length <= layout.payload.size
                        and x25_crc(frame[1:stop] + layout.crc_extra)
                        == frame[stop] | frame[stop + 1] << 8
                    ):
                        out.append(layout.decode(frame[MAVLINK2_HEADER_BYTES:stop]))
                    else:
                        out.extend(self._to_pymavlink(frame))
                elif magic == MAVLINK1_MAGIC:
                    if end - k < 2:
                        break
                    size = MAVLINK1_HEADER_BYTES + buffer[k + 1] + CRC_BYTES
                    if end - k < size:
                        break
                    out.extend(self._to_pymavlink(bytes(buffer[k : k + size])))
                    k += size
                else:  # no frame starts here: up to the next magic byte, to pymavlink
                    starts = (buffer.find(MAVLINK2_MAGIC, k), buffer.find(MAVLINK1_MAGIC, k))
                    stop = min((i for i in starts if i >= 0), default=end)
                    out.extend(self._to_pymavlink(bytes(buffer[k:stop])))
                    k = stop
        finally:
            del buffer[:k]  # (also when pymavlink raises: the bytes it had are used)
        return out
