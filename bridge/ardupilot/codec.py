"""ArduPilot's JSON SITL wire format: servo packets in, JSON state replies out.

docs/PROTOCOL.md section 6. A servo packet is little-endian ``uint16 magic, uint16
frame_rate, uint32 frame_count, uint16 pwm[N]``: 40 bytes with magic 18458 and 16
outputs, 72 bytes with magic 29569 and 32 outputs (SERVO_32_ENABLE)
(libraries/SITL/SIM_JSON.h, servo_packet_16 and servo_packet_32). Anything else is
a ``BadPacketError`` naming what is wrong.

A reply is one JSON object on a line of its own, a newline before and after it
(SIM_JSON.cpp's recv_fdm turns newlines into NULs and parses the text between the
last two: without the newline before it the first reply is never parsed), written
with no space anywhere (its parser skips the key and two characters, '":', then
sscanf's "[%f, %f, %f]" wants '[' at once: a space after a colon fails every
vector). Its fields, from the ``Truth`` after the step:

- ``timestamp``: simulated time [s] (absolute: ArduPilot advances its clock by the
  difference);
- ``imu.gyro`` body rates [rad/s, FRD] and ``imu.accel_body`` specific force
  [m/s^2, FRD]: about (0, 0, -9.81) level at rest;
- ``position`` [m, NED] from ArduPilot's origin (its ``-O lat,lon,alt,yaw``), by
  ArduPilot's own flat-earth law (``Origin.ned``) so that the latitude and
  longitude it computes back are ours;
- ``velocity`` [m/s, NED]; ``quaternion`` body -> NED (w, x, y, z), which it
  prefers to ``attitude``;
- ``airspeed``: the TRUE airspeed [m/s]. SIM_JSON.cpp stores it as the pitot's
  airspeed, which SITL's airspeed sensor takes as true airspeed and divides by
  its EAS2TAS at the altitude (AP_HAL_SITL/sitl_airspeed.cpp _update_airspeed):
  the sensor then reads the EAS a real pitot would. (Sending EAS, as the name
  ``airspeed`` in SIM_Aircraft suggests, was measured with real ArduPlane at
  KAEG: its airspeed read 1.1 x too low, EAS2TAS twice.) Without the field
  ArduPilot takes the ground speed, blind to our wind.
"""

import math
import struct
from typing import NamedTuple

from sitl.model.truth import Truth

MAGIC_16 = 18458  # servo_packet_16.magic
MAGIC_32 = 29569  # servo_packet_32.magic (SERVO_32_ENABLE = 1)
PACKET_16 = struct.Struct("<HHI16H")  # 40 bytes
PACKET_32 = struct.Struct("<HHI32H")  # 72 bytes
PACKETS = {PACKET_16.size: (MAGIC_16, PACKET_16), PACKET_32.size: (MAGIC_32, PACKET_32)}
MAX_PACKET_BYTES = PACKET_32.size
# ArduPilot's metres per 1e-7 degree of latitude (AP_Math/definitions.h LATLON_TO_M,
# its LOCATION_SCALING_FACTOR) and the floor of its longitude scale (Location.cpp)
LATLON_TO_M = 0.011131884502145034
DEG_E7 = 1.0e7
MIN_LONGITUDE_SCALE = 0.01


class BadPacketError(ValueError):
    """A datagram that is not a servo packet (wrong size or magic)."""


class ServoPacket(NamedTuple):
    """One servo packet: ArduPilot's rate [Hz], frame count and pulses [us] (servo 1 first)."""

    frame_rate_hz: int
    frame_count: int
    pwm_us: tuple[int, ...]


def decode_servo_packet(data: bytes | bytearray | memoryview) -> ServoPacket:
    """The servo packet in ``data``; BadPacketError for a wrong size or magic."""
    layout = PACKETS.get(len(data))
    if layout is None:
        raise BadPacketError(f"{len(data)} bytes: a servo packet has 40 or 72")
    magic, packet = layout
    fields = packet.unpack(data)
    if fields[0] != magic:
        raise BadPacketError(f"magic {fields[0]} in a {len(data)}-byte packet (want {magic})")
    return ServoPacket(fields[1], fields[2], fields[3:])


def encode_servo_packet(
    frame_count: int, pwm_us: tuple[int, ...], frame_rate_hz: int = 1200
) -> bytes:
    """ArduPilot's side: the packet of 16 or 32 pulses (the test peer and benchmark)."""
    if len(pwm_us) == 16:
        return PACKET_16.pack(MAGIC_16, frame_rate_hz, frame_count, *pwm_us)
    if len(pwm_us) == 32:
        return PACKET_32.pack(MAGIC_32, frame_rate_hz, frame_count, *pwm_us)
    raise ValueError(f"16 or 32 pulses, got {len(pwm_us)}")


class Origin:
    """ArduPilot's origin (``-O lat,lon,alt``) and its north/east law around it."""

    def __init__(self, lat_deg: float, lon_deg: float, alt_msl_m: float) -> None:
        """The origin [deg, deg, m MSL]."""
        self.lat_deg, self.lon_deg, self.alt_msl_m = lat_deg, lon_deg, alt_msl_m

    def ned(self, lat_deg: float, lon_deg: float, alt_msl_m: float) -> tuple[float, float, float]:
        """North, east, down [m] of a point from the origin, as ArduPilot measures them.

        Location::get_distance_NED_double: 1e-7 degree of latitude is LATLON_TO_M,
        of longitude that times the cosine of the mean latitude (at least 0.01);
        the inverse of what SIM_Aircraft's update_position does with ``position``
        (Location::offset). Longitude differences are wrapped to +-180 deg.
        """
        dlon = (lon_deg - self.lon_deg + 180.0) % 360.0 - 180.0
        scale = max(math.cos(math.radians(0.5 * (lat_deg + self.lat_deg))), MIN_LONGITUDE_SCALE)
        north = (lat_deg - self.lat_deg) * DEG_E7 * LATLON_TO_M
        east = dlon * DEG_E7 * LATLON_TO_M * scale
        return north, east, self.alt_msl_m - alt_msl_m


# The numbers' text: the timestamp exact ('%r', the shortest text that reads back
# the same double: ArduPilot steps its clock by the differences), the position (a
# double there) to 12 digits (0.1 um at 10 km), the rest to 9 digits, which read
# back as the same float32 (ArduPilot's Vector3f, Quaternion and float fields).
# Finite here (the simulation refuses a non-finite state): never 'nan', no spaces.
_REPLY = (
    '\n{"timestamp":%r,"imu":{"gyro":[%.9g,%.9g,%.9g],"accel_body":[%.9g,%.9g,%.9g]},'
    '"position":[%.12g,%.12g,%.12g],"velocity":[%.9g,%.9g,%.9g],'
    '"quaternion":[%.9g,%.9g,%.9g,%.9g],"airspeed":%.9g}\n'
)


def encode_reply(truth: Truth, origin: Origin) -> bytes:
    """The JSON reply (module docstring) of ``truth`` around ``origin``."""
    north, east, down = origin.ned(truth.lat_deg, truth.lon_deg, truth.alt_msl_m)
    text = _REPLY % (
        truth.time_s,
        *truth.angular_rate_body_radps,
        *truth.specific_force_body_mps2,
        north,
        east,
        down,
        *truth.velocity_ned_mps,
        *truth.quaternion,
        truth.true_airspeed_mps,
    )
    return text.encode("ascii")
