"""Missions built from geometry: a closed polygon of waypoints around a home.

``circuit`` is the mission ``sitl autopilot`` flies when none is given
(bridge.px4.autopilot_client) and the one its process test flies.
"""

import math

from sitl.autopilot.mission.executor import MissionItem
from sitl.geodesy import LocalFrame

DEFAULT_LEG_M = 2500.0
DEFAULT_ALT_REL_M = 300.0
DEFAULT_FIRST_COURSE_DEG = 40.0  # KAEG runway 04, the simulator's default heading


def circuit(
    home: LocalFrame,
    leg_m: float = DEFAULT_LEG_M,
    alt_rel_m: float = DEFAULT_ALT_REL_M,
    first_course_deg: float = DEFAULT_FIRST_COURSE_DEG,
    legs: int = 3,
) -> list[MissionItem]:
    """A closed polygon of ``legs`` legs of ``leg_m`` [m] from home, turning right.

    The first leg leaves home on ``first_course_deg`` [deg true]; the last waypoint is
    home; all at ``alt_rel_m`` [m above home].
    """
    north = east = 0.0
    items = []
    for k in range(legs):
        course = math.radians(first_course_deg) + k * 2.0 * math.pi / legs
        north += leg_m * math.cos(course)
        east += leg_m * math.sin(course)
        lat, lon = home.to_geodetic(north, east)
        items.append(MissionItem.waypoint(lat, lon, alt_rel_m))
    return items
