"""The MQTT payloads: one JSON object per message, SI units with the unit in every name.

Topics are ``<prefix>/<vehicle>/<kind>`` (bridge/mqtt/url.py). Every payload carries
``t_s``, the simulated time [s] it describes. Angles are degrees here (``*_deg``; the
core's radians are converted at this edge), heading and course true, in [0, 360);
velocities NED [m/s]; altitudes MSL or above home [m]; a non-finite number is ``null``.

kind: default rate, QoS, retained -- payload fields

- position: 10 Hz, 0 -- lat_deg, lon_deg, alt_msl_m, alt_rel_m, north_m, east_m (of home)
- attitude: 10 Hz, 0 -- roll_deg, pitch_deg, heading_deg, p_degps, q_degps, r_degps (FRD)
- velocity: 10 Hz, 0 -- vn_mps, ve_mps, vd_mps, ground_speed_mps, course_deg, climb_mps
- airspeed: 5 Hz, 0 -- true_mps, calibrated_mps, wind_n_mps, wind_e_mps, wind_d_mps
- mode: 1 Hz and on change, 0 -- mode (name), mode_number (ArduPlane), armed
- mission: 1 Hz and on events, 0 -- items, current, reached, complete, target_distance_m
- health: 1 Hz and on events, 0 -- sensors {name: {ok, faults}}, gps_fix, engine_ok
- events: each as it occurs, 1 -- source (autopilot/world), kind, message, seq, numbers
- status: at connect and close, 1, retained -- state "online" / "offline" (the last
  will), vehicle
- command/ack: each command, 1 -- ok, command, id, t_s or error (bridge/mqtt/commands.py)

Position, attitude, velocity and airspeed are the simulator's ground truth.
Rates are in simulated time (``--mqtt-rate KIND=HZ``; 0 switches a kind off); faster
than real time, more messages per wall second (the oldest are dropped, counted).
"""

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from sitl import frames

KINDS_PERIODIC = ("position", "attitude", "velocity", "airspeed", "mode", "mission", "health")
EVENTS = "events"
STATUS = "status"
COMMAND = "command"
ACK = "command/ack"

# Defaults [Hz of simulated time]: the position set at a ground station's map rate,
# the slow states once a second (and on change: see MqttService).
DEFAULT_RATES_HZ: Mapping[str, float] = {
    "position": 10.0,
    "attitude": 10.0,
    "velocity": 10.0,
    "airspeed": 5.0,
    "mode": 1.0,
    "mission": 1.0,
    "health": 1.0,
}
# QoS per topic: telemetry at most once (a newer sample follows), the rest at least once.
TELEMETRY_QOS = 0
EVENTS_QOS = 1
STATUS_QOS = 1
ACK_QOS = 1
COMMAND_QOS = 1
# Upper bound on a configured rate [Hz]: the simulator's own step rate (250 Hz).
MAX_RATE_HZ = 250.0


@dataclass(frozen=True)
class Message:
    """One message to publish: the topic's kind (suffix), its JSON text and delivery."""

    kind: str
    payload: str
    qos: int = TELEMETRY_QOS
    retain: bool = False


def parse_rates(items: Iterable[str]) -> dict[str, float]:
    """The default rates overridden by ``KIND=HZ`` items; ValueError names a bad one."""
    rates = dict(DEFAULT_RATES_HZ)
    for item in items:
        kind, eq, value = item.partition("=")
        if not eq or kind not in DEFAULT_RATES_HZ:
            raise ValueError(
                f"MQTT rate {item!r}: expected KIND=HZ, KIND one of {', '.join(KINDS_PERIODIC)}"
            )
        try:
            hz = float(value)
        except ValueError:
            raise ValueError(f"MQTT rate {item!r}: HZ must be a number") from None
        if not (math.isfinite(hz) and 0.0 <= hz <= MAX_RATE_HZ):
            raise ValueError(f"MQTT rate {item!r}: HZ must be in 0..{MAX_RATE_HZ:g} (0: off)")
        rates[kind] = hz
    return rates


def encode(payload: Mapping[str, Any]) -> str:
    """Compact JSON; NaN and infinities (not JSON) become null."""
    return json.dumps(_finite(payload), separators=(",", ":"), allow_nan=False)


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (recursively)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _deg360(angle_rad: float) -> float:
    """An angle [rad] as degrees in [0, 360)."""
    return math.degrees(angle_rad) % 360.0


def position(
    t_s: float,
    lat_deg: float,
    lon_deg: float,
    alt_msl_m: float,
    home_alt_msl_m: float,
    north_east_m: tuple[float, float],
) -> dict[str, Any]:
    """Geodetic position [deg, m MSL], altitude above home and north/east of home [m]."""
    return {
        "t_s": t_s,
        "lat_deg": lat_deg,
        "lon_deg": lon_deg,
        "alt_msl_m": alt_msl_m,
        "alt_rel_m": alt_msl_m - home_alt_msl_m,
        "north_m": north_east_m[0],
        "east_m": north_east_m[1],
    }


def attitude(
    t_s: float,
    quaternion: tuple[float, float, float, float],
    rates_body_radps: tuple[float, float, float],
) -> dict[str, Any]:
    """The book's Euler angles of ``quaternion`` (body FRD -> NED) and body rates, degrees."""
    roll, pitch, heading = frames.quaternion_to_euler(*quaternion)
    p, q, r = rates_body_radps
    return {
        "t_s": t_s,
        "roll_deg": math.degrees(roll),
        "pitch_deg": math.degrees(pitch),
        "heading_deg": _deg360(heading),
        "p_degps": math.degrees(p),
        "q_degps": math.degrees(q),
        "r_degps": math.degrees(r),
    }


def velocity(t_s: float, velocity_ned_mps: tuple[float, float, float]) -> dict[str, Any]:
    """Velocity over the ground NED [m/s], its horizontal speed, course and climb rate."""
    vn, ve, vd = velocity_ned_mps
    return {
        "t_s": t_s,
        "vn_mps": vn,
        "ve_mps": ve,
        "vd_mps": vd,
        "ground_speed_mps": math.hypot(vn, ve),
        "course_deg": _deg360(math.atan2(ve, vn)),
        "climb_mps": -vd,
    }


def airspeed(
    t_s: float,
    true_mps: float,
    calibrated_mps: float,
    wind_ned_mps: tuple[float, float, float],
) -> dict[str, Any]:
    """True and calibrated airspeed [m/s] and the wind (NED, the air's velocity) [m/s]."""
    wn, we, wd = wind_ned_mps
    return {
        "t_s": t_s,
        "true_mps": true_mps,
        "calibrated_mps": calibrated_mps,
        "wind_n_mps": wn,
        "wind_e_mps": we,
        "wind_d_mps": wd,
    }


def mode(t_s: float, name: str, number: int, armed: bool) -> dict[str, Any]:
    """The flight mode (name and ArduPlane number) and whether the vehicle is armed."""
    return {"t_s": t_s, "mode": name, "mode_number": number, "armed": armed}


def mission(
    t_s: float,
    items: int,
    current: int | None,
    reached: int,
    complete: bool,
    target_distance_m: float | None,
) -> dict[str, Any]:
    """Mission progress: items in all, current item (None: none), reached so far."""
    return {
        "t_s": t_s,
        "items": items,
        "current": current,
        "reached": reached,
        "complete": complete,
        "target_distance_m": target_distance_m,
    }


def health(
    t_s: float, sensor_faults: Mapping[str, list[str]], gps_fix: bool, engine_ok: bool
) -> dict[str, Any]:
    """Sensor health: per sensor the active fault kinds (ok: none), GPS fix, engine."""
    return {
        "t_s": t_s,
        "sensors": {
            name: {"ok": not faults, "faults": faults} for name, faults in sensor_faults.items()
        },
        "gps_fix": gps_fix,
        "engine_ok": engine_ok,
    }


def event(
    t_s: float,
    source: str,
    kind: str,
    message: str,
    seq: int | None = None,
    numbers: Mapping[str, float] | None = None,
) -> dict[str, Any]:
    """One event of the autopilot (mode, mission) or the world (fault, touchdown, crash)."""
    return {
        "t_s": t_s,
        "source": source,
        "kind": kind,
        "message": message,
        "seq": seq,
        "numbers": dict(numbers or {}),
    }


def status(state: str, vehicle: str) -> dict[str, Any]:
    """The retained status: ``online`` while connected, ``offline`` (the last will)."""
    return {"state": state, "vehicle": vehicle}
