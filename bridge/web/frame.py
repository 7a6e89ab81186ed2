"""The page's live frame: one JSON-able dict of the flight now (SI, the unit in every name).

Keys (the page's ``data-telemetry`` readouts carry the same names): ``t_s``; position
``lat_deg``, ``lon_deg``, ``alt_msl_m``, ``alt_m`` (above home), ``north_m``,
``east_m`` (of home, sitl.geodesy.LocalFrame); attitude ``roll_deg``, ``pitch_deg``,
``heading_deg`` (true, [0, 360)); ``course_deg``, ``gs_mps``, ``vs_mps`` (up);
``tas_mps``, ``cas_mps``; ``wind_n_mps``, ``wind_e_mps`` (where the air goes, NED);
controls ``aileron``, ``elevator``, ``rudder`` ([-1, 1], the book's signs),
``throttle``, ``brake`` ([0, 1]). With an autopilot that says them: ``mode``,
``armed``, ``current`` (item), ``dist_to_go_m``, ``target_alt_m`` (above home),
``target_airspeed_mps``, ``phase``. Angles in degrees at this edge (as MQTT's
payloads, bridge/mqtt/telemetry.py); non-finite numbers are sent as null.
"""

import math
from typing import TYPE_CHECKING, Any

from sitl import frames
from sitl.environment import atmosphere
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls

if TYPE_CHECKING:
    from sitl.autopilot.autopilot import Autopilot
    from sitl.model.truth import Truth

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]


def kinematics(
    t_s: float,
    home: LocalFrame,
    lat_deg: float,
    lon_deg: float,
    alt_msl_m: float,
    quaternion: Quaternion,
    velocity_ned_mps: Vector3,
    tas_mps: float,
    cas_mps: float,
    wind_ned_mps: Vector3,
) -> dict[str, Any]:
    """Position, attitude (quaternion body FRD -> NED), velocity and air data as frame keys."""
    roll, pitch, heading = frames.quaternion_to_euler(*quaternion)
    north, east = home.to_ne(lat_deg, lon_deg)
    vn, ve, vd = velocity_ned_mps
    return {
        "t_s": t_s,
        "lat_deg": lat_deg,
        "lon_deg": lon_deg,
        "alt_msl_m": alt_msl_m,
        "alt_m": alt_msl_m - home.alt_msl_m,
        "north_m": north,
        "east_m": east,
        "roll_deg": math.degrees(roll),
        "pitch_deg": math.degrees(pitch),
        "heading_deg": math.degrees(heading) % 360.0,
        "course_deg": math.degrees(math.atan2(ve, vn)) % 360.0,
        "gs_mps": math.hypot(vn, ve),
        "vs_mps": -vd,
        "tas_mps": tas_mps,
        "cas_mps": cas_mps,
        "wind_n_mps": wind_ned_mps[0],
        "wind_e_mps": wind_ned_mps[1],
    }


def controls(c: Controls) -> dict[str, float]:
    """The normalised controls as frame keys."""
    return {
        "aileron": c.aileron,
        "elevator": c.elevator,
        "rudder": c.rudder,
        "throttle": c.throttle,
        "brake": c.brake,
    }


def truth_frame(truth: "Truth", home: LocalFrame, flown: Controls) -> dict[str, Any]:
    """The frame of the simulator's ground truth and the controls flown."""
    frame = kinematics(
        truth.time_s,
        home,
        truth.lat_deg,
        truth.lon_deg,
        truth.alt_msl_m,
        truth.quaternion,
        truth.velocity_ned_mps,
        truth.true_airspeed_mps,
        atmosphere.calibrated_airspeed_mps(truth.impact_pressure_pa),
        truth.wind_ned_mps,
    )
    frame.update(controls(flown))
    return frame


def autopilot_fields(autopilot: "Autopilot", north_m: float, east_m: float) -> dict[str, Any]:
    """The built-in autopilot's mode, arming, current item, distance to go and targets."""
    status = autopilot.status
    executor = autopilot.executor
    fields: dict[str, Any] = {
        "mode": autopilot.mode.name,
        "armed": autopilot.armed,
        "current": None if executor is None else executor.current,
        "dist_to_go_m": None,
        "target_alt_m": None,
        "target_airspeed_mps": None,
        "phase": None,
    }
    if status is not None:
        fields["target_alt_m"] = status.alt_cmd_rel_m
        fields["target_airspeed_mps"] = status.airspeed_cmd_mps
        fields["phase"] = status.phase
        if status.target is not None:
            tn, te = status.target.target_ne_m
            fields["dist_to_go_m"] = math.hypot(tn - north_m, te - east_m)
    return fields
