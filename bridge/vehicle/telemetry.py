"""The vehicle's telemetry messages (SI in, MAVLink units out).

GLOBAL_POSITION_INT, ATTITUDE, ATTITUDE_QUATERNION and VFR_HUD are built from a
``Snapshot`` (position, attitude, air data at one instant), HEARTBEAT from the mode
and arming state: the live vehicle fills the snapshot from the autopilot's estimate
(``snapshot``: what a flight controller reports), the replay of a recording from
the recorded truth (bridge.recording.replay), so both send the same messages. The
other messages read the FlightLoop. GPS_RAW_INT is the last GPS reading (the
truth with a 3D fix when the world has no sensors). Times: time_boot_ms and time_usec are simulated
time since the start. Units on the wire: degE7, mm, cm/s, cdeg, mV as MAVLink
defines each field.

There is no battery model: BATTERY_STATUS and SYS_STATUS report a nominal voltage
(``NOMINAL_BATTERY_MV``) and "unknown" (-1) for current and remaining charge.
"""

import math
from dataclasses import dataclass, field
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.units import int16, int32, uint16_or_unknown
from bridge.vehicle.modes import Identity, base_mode, custom_mode
from sitl.autopilot.control.landing import LandPhase
from sitl.autopilot.control.takeoff import TakeoffPhase
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.modes import Mode
from sitl.geodesy import LocalFrame
from sitl.sensors import GpsReading

NOMINAL_BATTERY_MV = 12600  # a 3-cell pack, full (no battery model)
UNKNOWN = -1
INT16_MAX = 32767
UINT16_MAX = 65535
CELLS_UNUSED = [UINT16_MAX] * 10  # BATTERY_STATUS.voltages: cells not present
MM_PER_M = 1000.0
CM_PER_M = 100.0
DEGE7 = 1.0e7

S = mavlink  # (short name for the enum constants)
SENSORS_ALWAYS = (
    S.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | S.MAV_SYS_STATUS_SENSOR_3D_MAG
    | S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | S.MAV_SYS_STATUS_SENSOR_GPS
    | S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | S.MAV_SYS_STATUS_AHRS
    | S.MAV_SYS_STATUS_GEOFENCE
    | S.MAV_SYS_STATUS_PREARM_CHECK
)


@dataclass
class Health:
    """What the vehicle knows is failing (from the SIM_* failure injection and the loop)."""

    failed: set[str] = field(default_factory=set)  # "mag", "baro", "airspeed", "engine"


@dataclass(frozen=True)
class Snapshot:
    """The vehicle at one instant, as its position, attitude and air-data messages say.

    Geodetic position (WGS-84, altitude MSL [m]), ground velocity NED [m/s];
    attitude body FRD -> NED (roll, pitch, heading [rad]; the quaternion w x y z),
    body rates [rad/s]; calibrated airspeed [m/s]; throttle 0..1. ``time_boot_ms``
    stamps the messages [ms since the start, uint32].
    """

    time_boot_ms: int
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    velocity_ned_mps: tuple[float, float, float]
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    rates_body_radps: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    airspeed_mps: float
    throttle: float


def time_boot_ms(loop: FlightLoop) -> int:
    """Simulated time [ms] since the start, as uint32."""
    return int(loop.time_s * 1000.0) & 0xFFFFFFFF


def snapshot(loop: FlightLoop) -> Snapshot:
    """The autopilot's estimate now, and the throttle it commands."""
    e = loop.estimate
    return Snapshot(
        time_boot_ms=time_boot_ms(loop),
        lat_deg=e.lat_deg,
        lon_deg=e.lon_deg,
        alt_msl_m=e.alt_msl_m,
        velocity_ned_mps=e.velocity_ned_mps,
        roll_rad=e.roll_rad,
        pitch_rad=e.pitch_rad,
        heading_rad=e.heading_rad,
        rates_body_radps=e.rates_body_radps,
        quaternion=e.quaternion,
        airspeed_mps=e.calibrated_airspeed_mps,
        throttle=loop.controls.throttle,
    )


def _time_usec(loop: FlightLoop) -> int:
    return int(loop.time_s * 1.0e6)


def _cdeg_heading(heading_rad: float) -> int:
    return round(math.degrees(heading_rad) * 100.0) % 36000


def heartbeat(identity: Identity, mode: Mode, armed: bool, status: int) -> Any:
    """HEARTBEAT of a fixed wing in ``mode``."""
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_FIXED_WING,
        identity.autopilot,
        base_mode(mode, armed),
        custom_mode(identity, mode),
        status,
        3,  # mavlink_version
    )


def system_status(loop: FlightLoop) -> int:
    """HEARTBEAT.system_status: STANDBY disarmed, ACTIVE armed, EMERGENCY after a crash."""
    if loop.error is not None:
        return mavlink.MAV_STATE_EMERGENCY
    if not loop.active:
        return mavlink.MAV_STATE_BOOT
    return mavlink.MAV_STATE_ACTIVE if loop.autopilot.armed else mavlink.MAV_STATE_STANDBY


def ready_to_arm(loop: FlightLoop) -> bool:
    """The pre-arm check: the estimator flies and has a position, nothing crashed."""
    return loop.active and loop.estimate.gps_ok and loop.error is None


def sys_status(loop: FlightLoop, health: Health, fence_breached: bool) -> Any:
    """SYS_STATUS: sensors present, enabled and healthy; nominal battery."""
    present = SENSORS_ALWAYS
    enabled = present
    if getattr(loop.autopilot.params, "fence_radius_m", 0.0) <= 0.0:
        enabled &= ~S.MAV_SYS_STATUS_GEOFENCE  # present and healthy, not enabled
    bad = 0
    if not loop.estimate.gps_ok:
        bad |= S.MAV_SYS_STATUS_SENSOR_GPS
    if "mag" in health.failed:
        bad |= S.MAV_SYS_STATUS_SENSOR_3D_MAG
    if "baro" in health.failed:
        bad |= S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    if "airspeed" in health.failed:
        bad |= S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    if "engine" in health.failed:
        bad |= S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    if fence_breached:
        bad |= S.MAV_SYS_STATUS_GEOFENCE
    if not ready_to_arm(loop):
        bad |= S.MAV_SYS_STATUS_PREARM_CHECK
    return mavlink.MAVLink_sys_status_message(
        present,
        enabled,
        present & ~bad,
        0,  # load
        NOMINAL_BATTERY_MV,
        UNKNOWN,
        UNKNOWN,
        0,
        0,
        0,
        0,
        0,
        0,
    )


TAKEOFF_PHASES = frozenset(p.value for p in TakeoffPhase if p is not TakeoffPhase.DONE)
LANDING_PHASES = frozenset(p.value for p in LandPhase if p is not LandPhase.STOPPED)


def landed_state(in_air: bool, phase: str | None) -> int:
    """MAV_LANDED_STATE from the autopilot's in-air decision and its take-off/landing phase.

    ``phase`` is ``AutopilotStatus.phase``: a runway take-off's roll and climb are
    TAKEOFF, a landing's approach, flare and rollout are LANDING (PX4 reports the
    same states from its land detector and navigator); otherwise in the air or not.
    """
    if phase in TAKEOFF_PHASES:
        return mavlink.MAV_LANDED_STATE_TAKEOFF
    if phase in LANDING_PHASES:
        return mavlink.MAV_LANDED_STATE_LANDING
    return mavlink.MAV_LANDED_STATE_IN_AIR if in_air else mavlink.MAV_LANDED_STATE_ON_GROUND


def extended_sys_state(loop: FlightLoop) -> Any:
    """EXTENDED_SYS_STATE: the landed state of ``landed_state`` (no VTOL state)."""
    ap = loop.autopilot
    status = ap.status
    landed = landed_state(ap.in_air, None if status is None else status.phase)
    return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, landed)


def global_position_int(s: Snapshot, home_alt_msl_m: float) -> Any:
    """GLOBAL_POSITION_INT: altitude MSL and above ``home_alt_msl_m`` [m], heading."""
    vn, ve, vd = s.velocity_ned_mps
    return mavlink.MAVLink_global_position_int_message(
        s.time_boot_ms,
        int32(s.lat_deg * DEGE7),
        int32(s.lon_deg * DEGE7),
        int32(s.alt_msl_m * MM_PER_M),
        int32((s.alt_msl_m - home_alt_msl_m) * MM_PER_M),
        int16(vn * CM_PER_M),
        int16(ve * CM_PER_M),
        int16(vd * CM_PER_M),
        _cdeg_heading(s.heading_rad),
    )


def attitude(s: Snapshot) -> Any:
    """ATTITUDE: roll, pitch, heading [rad], body rates [rad/s]."""
    p, q, r = s.rates_body_radps
    return mavlink.MAVLink_attitude_message(
        s.time_boot_ms, s.roll_rad, s.pitch_rad, s.heading_rad, p, q, r
    )


def attitude_quaternion(s: Snapshot) -> Any:
    """ATTITUDE_QUATERNION (body FRD -> NED, w x y z), body rates [rad/s]."""
    w, x, y, z = s.quaternion
    p, q, r = s.rates_body_radps
    return mavlink.MAVLink_attitude_quaternion_message(
        s.time_boot_ms, w, x, y, z, p, q, r, [0.0, 0.0, 0.0, 0.0]
    )


def gps_raw_int(loop: FlightLoop, gps: GpsReading | None) -> Any:
    """GPS_RAW_INT of the last GPS reading (or the truth with a 3D fix without sensors)."""
    if gps is None:
        t = loop.truth
        vn, ve, _ = t.velocity_ned_mps
        fix, sats = mavlink.GPS_FIX_TYPE_3D_FIX, 10
        lat, lon, alt = t.lat_deg, t.lon_deg, t.alt_msl_m
        speed, course, eph, epv = math.hypot(vn, ve), math.degrees(math.atan2(ve, vn)), 1.0, 1.5
    else:
        fix, sats = int(gps.fix_type), gps.satellites_visible
        lat, lon, alt = gps.lat_deg, gps.lon_deg, gps.alt_msl_m
        speed, eph, epv = gps.ground_speed_mps, gps.eph_m, gps.epv_m
        course = gps.course_over_ground_deg if gps.course_over_ground_deg is not None else math.nan
    finite = math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)
    return mavlink.MAVLink_gps_raw_int_message(
        _time_usec(loop),
        fix,
        int32(lat * DEGE7) if finite else 0,
        int32(lon * DEGE7) if finite else 0,
        int32(alt * MM_PER_M) if finite else 0,
        uint16_or_unknown(eph * CM_PER_M),
        uint16_or_unknown(epv * CM_PER_M),
        uint16_or_unknown(speed * CM_PER_M),
        round(course * 100.0) % 36000 if math.isfinite(course) else UINT16_MAX,
        sats,
    )


def vfr_hud(s: Snapshot) -> Any:
    """VFR_HUD: calibrated airspeed, ground speed, heading [deg], throttle [%], alt MSL, climb."""
    vn, ve, vd = s.velocity_ned_mps
    return mavlink.MAVLink_vfr_hud_message(
        s.airspeed_mps,
        math.hypot(vn, ve),
        _cdeg_heading(s.heading_rad) // 100,
        round(s.throttle * 100.0),
        s.alt_msl_m,
        -vd,
    )


def battery_status() -> Any:
    """BATTERY_STATUS: nominal voltage, the rest unknown (no battery model)."""
    return mavlink.MAVLink_battery_status_message(
        0,
        mavlink.MAV_BATTERY_FUNCTION_ALL,
        mavlink.MAV_BATTERY_TYPE_LIPO,
        INT16_MAX,
        [NOMINAL_BATTERY_MV, *CELLS_UNUSED[:9]],
        UNKNOWN,
        UNKNOWN,
        UNKNOWN,
        UNKNOWN,
    )


def home_position(home: LocalFrame, loop: FlightLoop) -> Any:
    """HOME_POSITION (local position of home 0, 0, 0; no approach)."""
    return mavlink.MAVLink_home_position_message(
        int32(home.lat_deg * DEGE7),
        int32(home.lon_deg * DEGE7),
        int32(home.alt_msl_m * MM_PER_M),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        _time_usec(loop),
    )


def mission_current(seq: int, total: int, state: int, in_mission: bool) -> Any:
    """MISSION_CURRENT (seq on the wire, total without home, MISSION_STATE, mode)."""
    return mavlink.MAVLink_mission_current_message(seq, total, state, 1 if in_mission else 2)


def nav_controller_output(loop: FlightLoop) -> Any:
    """NAV_CONTROLLER_OUTPUT from the autopilot's last status (zeros without a target)."""
    status = loop.autopilot.status
    e = loop.estimate
    if status is None or status.target is None:
        return mavlink.MAVLink_nav_controller_output_message(
            math.degrees(e.roll_rad), math.degrees(e.pitch_rad), 0, 0, 0, 0.0, 0.0, 0.0
        )
    home = loop.autopilot.home
    north, east = home.to_ne(e.lat_deg, e.lon_deg) if home is not None else (0.0, 0.0)
    dn, de = status.target.target_ne_m[0] - north, status.target.target_ne_m[1] - east
    bearing = round(math.degrees(math.atan2(de, dn)))
    alt_rel = e.alt_msl_m - (home.alt_msl_m if home is not None else 0.0)
    xtrack = status.guidance.cross_track_m if status.guidance is not None else 0.0
    return mavlink.MAVLink_nav_controller_output_message(
        math.degrees(status.bank_cmd_rad),
        math.degrees(status.pitch_cmd_rad),
        bearing,  # nav_bearing: towards the target (L1 aims ahead of it)
        bearing,
        min(UINT16_MAX, int(math.hypot(dn, de))),
        status.alt_cmd_rel_m - alt_rel,
        status.airspeed_cmd_mps - e.airspeed_mps,
        xtrack if math.isfinite(xtrack) else 0.0,
    )


def statustext(severity: int, text: str, message_id: int) -> list[Any]:
    """STATUSTEXT(s): up to 50 ASCII characters each; longer texts in chunks sharing an id."""
    data = text.encode("ascii", errors="replace")  # (char[50]: ASCII for every client)
    if len(data) <= 50:
        return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
    chunks = [data[i : i + 50] for i in range(0, len(data), 50)]
    out = [
        mavlink.MAVLink_statustext_message(severity, c, message_id & 0xFFFF, k)
        for k, c in enumerate(chunks)
    ]
    if len(chunks[-1]) == 50:  # the text ends with a chunk shorter than 50 (or empty)
        out.append(mavlink.MAVLink_statustext_message(severity, b"", message_id, len(chunks)))
    return out
