"""What the launcher tests share: a short mission near KABQ and a check that a process is gone."""

import os
from pathlib import Path

from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import save_mission
from sitl.autopilot.mission.mission_file import MissionFile
from sitl.geodesy import LocalFrame

HOME = LocalFrame(35.0844, -106.6504, 1632.0)


def plan(tmp_path: Path) -> Path:
    """A take-off due north and two waypoints, as a .plan in ``tmp_path``."""

    def at(north: float, east: float, alt: float, command: int = Command.NAV_WAYPOINT):
        lat, lon = HOME.to_geodetic(north, east)
        return MissionItem(command, round(lat, 7), round(lon, 7), alt)

    items = (at(2000, 0, 100, Command.NAV_TAKEOFF), at(4000, 0, 200), at(4000, 3000, 200))
    path = tmp_path / "m.plan"
    save_mission(path, MissionFile(items=items, home=(HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m)))
    return path


def gone(pid: int) -> bool:
    """True when no process ``pid`` exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False
