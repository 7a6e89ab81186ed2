"""FGNetFDM version 24: FlightGear's native FDM packet, 408 bytes, big-endian (network order).

The layout is FlightGear's src/Network/net_fdm.hxx (class FGNetFDM, FG_NET_FDM_VERSION
24, FlightGear 2020.3 as Debian ships it; pymavlink's fgFDM packs the same): uint32
version, uint32 padding; double longitude, latitude [rad], altitude [m MSL]; float agl
[m], phi, theta, psi, alpha, beta [rad]; phidot, thetadot, psidot [rad/s], vcas [kt],
climb_rate [ft/s], v_north, v_east, v_down [ft/s], v_wind_body_north, _east, _down
[ft/s, relative to the air mass]; A_X_pilot, A_Y_pilot, A_Z_pilot [ft/s^2]; stall_warning
[0, 1], slip_deg [deg]; uint32 num_engines, eng_state[4]; float rpm, fuel_flow, fuel_px,
egt, cht, mp_osi, tit, oil_temp, oil_px [4 each]; uint32 num_tanks, float
fuel_quantity[4]; uint32 num_wheels, wow[3]; float gear_pos, gear_steer,
gear_compression [3 each]; uint32 cur_time [s, Unix], int32 warp [s], float visibility
[m]; float elevator, elevator_trim_tab, left_flap, right_flap, left_aileron,
right_aileron, rudder, nose_wheel, speedbrake, spoilers (normalised).

FlightGear fills vcas from get_V_calibrated_kts and phidot, thetadot, psidot from the
Euler angles' rates (its native_fdm.cxx), so do we (pymavlink's fgFDM labels vcas fps:
FlightGear's own code is the reference). The surfaces are the
simulator's normalised controls (the book's signs: FlightGear's c172p moves its
surfaces the same way for the same sign: positive elevator trailing edge down, pitch
down); the gear is fixed and down; one engine, running unless failed.
"""

import math
import struct
from dataclasses import dataclass

from sitl import frames
from sitl.constants import FOOT_M, KNOT_MPS

VERSION = 24
PACKET = struct.Struct(">II ddd 6f 11f 3f 2f I4I 36f I4f I3I 9f Iif 10f")
SIZE = 408  # bytes (net_fdm.hxx's sizeof(FGNetFDM))
ENGINE_OFF, ENGINE_RUNNING = 0, 2  # eng_state (net_fdm.hxx: off, cranking, running)
VISIBILITY_M = 20_000.0  # a clear day: FlightGear's default visibility
RPM_PER_RADPS = 60.0 / (2.0 * math.pi)
# Weight on wheels below this height of the centre of gravity above the ground [m]: the
# c172 stands with it ~1.2 m above the tyres' contact (its profile's gear positions).
WOW_AGL_M = 1.5
assert PACKET.size == SIZE


@dataclass(frozen=True)
class FdmInput:
    """What one packet says, in the simulator's units (SI, radians, NED, body FRD)."""

    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    agl_m: float
    quaternion: tuple[float, float, float, float]  # body -> NED
    rates_body_radps: tuple[float, float, float]
    velocity_ned_mps: tuple[float, float, float]
    wind_ned_mps: tuple[float, float, float]
    cas_mps: float
    specific_force_body_mps2: tuple[float, float, float]
    aileron: float
    elevator: float
    rudder: float
    prop_speed_radps: float
    engine_running: bool
    unix_time_s: int


def pack(x: FdmInput) -> bytes:
    """The 408-byte FGNetFDM v24 packet of ``x``."""
    roll, pitch, heading = frames.quaternion_to_euler(*x.quaternion)
    c = frames.quaternion_to_dcm(*x.quaternion)
    vn, ve, vd = x.velocity_ned_mps
    wn, we, wd = x.wind_ned_mps
    u, v, w = frames.ned_to_body(c, vn - wn, ve - we, vd - wd)  # air-relative, body
    airspeed = math.sqrt(u * u + v * v + w * w)
    alpha = math.atan2(w, u)
    beta = math.asin(v / airspeed) if airspeed > 0.0 else 0.0
    ft = 1.0 / FOOT_M
    ax, ay, az = (a * ft for a in x.specific_force_body_mps2)
    wow = 1 if x.agl_m < WOW_AGL_M else 0
    zeros4 = (0.0,) * 4
    engine = (ENGINE_RUNNING if x.engine_running else ENGINE_OFF, 0, 0, 0)
    rpm = (x.prop_speed_radps * RPM_PER_RADPS, 0.0, 0.0, 0.0)
    return PACKET.pack(
        VERSION,
        0,
        math.radians(x.lon_deg),
        math.radians(x.lat_deg),
        x.alt_msl_m,
        x.agl_m,
        roll,
        pitch,
        heading,
        alpha,
        beta,
        *frames.euler_rates(roll, pitch, *x.rates_body_radps),
        x.cas_mps / KNOT_MPS,
        -vd * ft,
        vn * ft,
        ve * ft,
        vd * ft,
        u * ft,
        v * ft,
        w * ft,
        ax,
        ay,
        az,
        0.0,  # stall_warning
        0.0,  # slip_deg
        1,
        *engine,
        *rpm,
        *zeros4 * 8,  # fuel_flow .. oil_px
        0,  # num_tanks
        *zeros4,
        3,  # num_wheels
        wow,
        wow,
        wow,
        1.0,
        1.0,
        1.0,  # gear_pos: down
        0.0,
        0.0,
        0.0,  # gear_steer
        0.0,
        0.0,
        0.0,  # gear_compression
        x.unix_time_s & 0xFFFFFFFF,
        0,  # warp
        VISIBILITY_M,
        x.elevator,
        0.0,  # elevator_trim_tab
        0.0,
        0.0,  # flaps
        x.aileron,
        -x.aileron,  # right aileron moves opposite the left
        x.rudder,
        x.rudder,  # nose wheel steers with the rudder pedals
        0.0,
        0.0,
    )
