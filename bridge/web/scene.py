"""The page's scene: what does not move (home, runway, the mission, the aircraft's size).

Sent once when a page connects and again when the mission changes (a ground station's
upload). Local metric frame: north/east [m] of home (sitl.geodesy.LocalFrame), altitudes
above home [m]. Loiter items carry their circle's radius [m] (param3, MAV_CMD_NAV_LOITER_*;
0: the autopilot's WP_LOITER_RAD), a NAV_RETURN_TO_LAUNCH item the circle about home.
"""

import math
from collections.abc import Sequence
from typing import Any

from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import AircraftProfile

# The runway drawn at home (the simulator's runway start is at home on its heading):
# KAEG 04/22, 7398 ft x 100 ft (FAA airport data), its threshold this far behind home.
RUNWAY_LENGTH_M = 2255.0
RUNWAY_WIDTH_M = 30.0
RUNWAY_BEHIND_HOME_M = 100.0
# Fuselage length and tail span as fractions of the wing span, for the 3D model: the
# c172's 8.28 m and 3.45 m over its 11.0 m span (Cessna 172S Pilot's Operating Handbook).
FUSELAGE_PER_SPAN = 0.75
TAIL_SPAN_PER_SPAN = 0.31
LOITERS = (Command.NAV_LOITER_UNLIM, Command.NAV_LOITER_TURNS, Command.NAV_LOITER_TIME)


def mission_items(
    items: Sequence[MissionItem], home: LocalFrame, loiter_radius_m: float
) -> list[dict[str, Any]]:
    """Every item with its command name, north/east of home [m], altitude and circle radius."""
    out = []
    for seq, item in enumerate(items):
        positioned = item.lat_deg != 0.0 or item.lon_deg != 0.0
        north, east = home.to_ne(item.lat_deg, item.lon_deg) if positioned else (0.0, 0.0)
        radius = None
        if item.command in LOITERS:
            radius = abs(item.param3) or loiter_radius_m
        elif item.command == Command.NAV_RETURN_TO_LAUNCH:
            radius = loiter_radius_m
        try:
            name = Command(item.command).name
        except ValueError:
            name = f"CMD_{item.command}"
        out.append(
            {
                "seq": seq,
                "command": name,
                "positioned": positioned or item.command == Command.NAV_RETURN_TO_LAUNCH,
                "north_m": north,
                "east_m": east,
                "alt_m": item.alt_m,
                "loiter_radius_m": radius,
            }
        )
    return out


def aircraft(profile: AircraftProfile) -> dict[str, Any]:
    """The 3D model's sizes [m] from the profile's span and mean chord."""
    span = profile.geometry.span
    return {
        "name": profile.name,
        "span_m": span,
        "chord_m": profile.geometry.mean_chord,
        "length_m": FUSELAGE_PER_SPAN * span,
        "tail_span_m": TAIL_SPAN_PER_SPAN * span,
    }


def scene(
    home: LocalFrame,
    runway_heading_rad: float,
    items: Sequence[MissionItem],
    profile: AircraftProfile,
    loiter_radius_m: float,
    source: str,
) -> dict[str, Any]:
    """The scene message: home, runway, mission, aircraft; ``source`` names the autopilot."""
    return {
        "type": "scene",
        "source": source,
        "home": {"lat_deg": home.lat_deg, "lon_deg": home.lon_deg, "alt_msl_m": home.alt_msl_m},
        "runway": {
            "heading_deg": math.degrees(runway_heading_rad) % 360.0,
            "length_m": RUNWAY_LENGTH_M,
            "width_m": RUNWAY_WIDTH_M,
            "behind_home_m": RUNWAY_BEHIND_HOME_M,
        },
        "items": mission_items(items, home, loiter_radius_m),
        "loiter_radius_m": loiter_radius_m,
        "aircraft": aircraft(profile),
    }
