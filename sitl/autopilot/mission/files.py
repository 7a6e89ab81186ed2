"""Mission files: QGroundControl ``.plan`` (JSON) and ``QGC WPL 110`` waypoint files.

Reads and writes the two formats ground stations already use (docs/PROTOCOL.md section 4),
as ``MissionFile``: the home (lat, lon [deg], alt MSL [m]) and ``MissionItem``s in SI
with altitudes above the home [m], as the mission executor wants them. Pure: files
in, values out, no sockets.

What a file may hold, per item frame (MAV_FRAME numbers, MAVLink common.xml):

| frame                            | altitude in the file | read as                      |
|----------------------------------|----------------------|------------------------------|
| 3 GLOBAL_RELATIVE_ALT, 6 ..._INT | above home [m]       | as is                        |
| 0 GLOBAL, 5 GLOBAL_INT           | MSL [m]              | minus the home altitude      |
| 2 MISSION                        | none (DO items)      | params 5..7 kept as numbers  |
| others (local, terrain 10, ...)  | -                    | refused, with the reason     |

RTL, DO_JUMP, DO_CHANGE_SPEED and DO_SET_HOME "here" have no position: their frame
is not looked at (ground stations write them in 0, 2 or 3) and params 5..7 read as 0.
A command the executor does not know keeps params 5..7 as a position when a global
frame gives it a lat/lon other than 0, 0, else as plain numbers.

Items are written in frame 3 (with a position) or 2 (without one). Sequence numbers
in the files count the home as 0 (WPL line 0; QGC's doJumpId starts at 1), the
executor's DO_JUMP target is an index into ``items`` (0 = the first item): a
DO_JUMP's param1 is translated both ways. NaN / null in params 1..4 ("no change",
QGC writes null) is read as 0. ``autoContinue`` and WPL's CURRENT column are read,
checked and not kept (the executor always continues). A .plan's geoFence and
rallyPoints are kept as they are (JSON) and written back; nothing here flies them.

QGC survey ``ComplexItem``s are expanded from the items QGC saves with them
(``TransectStyleComplexItem.Items``); complex items without those (a fixed-wing
landing pattern, a structure scan) are refused, naming the item.

Bad input raises ``MissionFileError`` (a ValueError) naming the file, the line (WPL)
or the JSON field path (plan, e.g. ``mission.items[3].params[4]``), and the reason.
Writers check the mission first and replace the file in one step, so a refused
mission never leaves a half-written file.
"""

import math
import os
from pathlib import Path

from sitl.autopilot.mission.executor import Command
from sitl.autopilot.mission.mission_file import MissionFile, MissionFileError, read_text
from sitl.autopilot.mission.plan import parse_plan, write_plan
from sitl.autopilot.mission.wpl import parse_waypoints, write_waypoints

PLAN_SUFFIXES = frozenset({".plan"})
WAYPOINTS_SUFFIXES = frozenset({".waypoints", ".txt", ".wpl"})


def load_mission(path: str | os.PathLike[str]) -> MissionFile:
    """Read a .plan or a QGC WPL file, by suffix, else by content."""
    suffix = Path(path).suffix.lower()
    text = read_text(path)
    if suffix in PLAN_SUFFIXES:
        return parse_plan(text, path)
    if suffix in WAYPOINTS_SUFFIXES:
        return parse_waypoints(text, path)
    start = text.lstrip()
    if start.startswith("{"):
        return parse_plan(text, path)
    if start.startswith("QGC WPL"):
        return parse_waypoints(text, path)
    raise MissionFileError(path, None, "neither a QGC plan (JSON) nor a QGC WPL 110 waypoint file")


def save_mission(path: str | os.PathLike[str], mission: MissionFile) -> None:
    """Write ``mission`` as a .plan or a QGC WPL file, by the suffix of ``path``."""
    suffix = Path(path).suffix.lower()
    if suffix in PLAN_SUFFIXES:
        write_plan(path, mission)
    elif suffix in WAYPOINTS_SUFFIXES:
        write_waypoints(path, mission)
    else:
        raise MissionFileError(path, None, f"unknown suffix {suffix!r} (.plan or .waypoints)")


def takeoff_course_rad(mission: MissionFile) -> float | None:
    """True course [rad] from the home to the first NAV_TAKEOFF's position, if it has one.

    A runway take-off climbs along this line (PX4 reads a fixed-wing take-off item so):
    a runner may put the aircraft on the runway at the home facing this way. None when
    the mission has no home, no take-off, or a take-off without a position.
    """
    if mission.home is None:
        return None
    for item in mission.items:
        if item.command == Command.NAV_TAKEOFF:
            if (item.lat_deg, item.lon_deg) == (0.0, 0.0):
                return None
            north, east = mission.local_frame().to_ne(item.lat_deg, item.lon_deg)
            return math.atan2(east, north) % (2.0 * math.pi)
    return None
