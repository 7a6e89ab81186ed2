"""A mission as files hold it (``MissionFile``), and the item rules both formats share.

The formats' constants (QGC plan versions, MAV_FRAME numbers, the commands with and
without a position), the error a refused file raises, and the conversion of one raw
item (frame, command, params 1..7) into a ``MissionItem`` in SI with its altitude
above the home; ``sitl.autopilot.mission.files`` says what a file may hold.
"""

import math
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.geodesy import LocalFrame

# --- the formats' constants
# QGC plan: PlanMasterController kPlanFileType/kPlanFileVersion; MissionController
# _missionFileVersion 2; GeoFenceController and RallyPointController save version 2.
PLAN_FILE_TYPE = "Plan"


PLAN_FILE_VERSION = 1


PLAN_MISSION_VERSION = 2


PLAN_GEOFENCE_VERSION = 2


PLAN_RALLY_VERSION = 2


GROUND_STATION = "sitl-bridge"


EMPTY_GEOFENCE: Mapping[str, Any] = {
    "circles": [],
    "polygons": [],
    "version": PLAN_GEOFENCE_VERSION,
}


EMPTY_RALLY_POINTS: Mapping[str, Any] = {"points": [], "version": PLAN_RALLY_VERSION}


# MAV_AUTOPILOT_ARDUPILOTMEGA: the identity of our vehicle (docs/PROTOCOL.md section 2);
# MAV_TYPE_FIXED_WING.
FIRMWARE_TYPE_ARDUPILOT = 3


VEHICLE_TYPE_FIXED_WING = 1


# QGC's default hover speed [m/s] (a multirotor figure, written because QGC does).
QGC_DEFAULT_HOVER_SPEED_MPS = 5.0


# QGroundControlQmlGlobal::AltMode: AltitudeModeRelative 1 (the plan-wide mode too).
QGC_ALTITUDE_MODE_RELATIVE = 1


WPL_HEADER = "QGC WPL 110"


WPL_COLUMNS = 12  # INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X/LAT Y/LON Z/ALT AUTOCONTINUE


WPL_PARAM_NAMES = ("P1", "P2", "P3", "P4", "LAT", "LON", "ALT")


PLAN_PARAM_COUNT = 7


# MAV_FRAME numbers (common.xml).
FRAME_GLOBAL = 0


FRAME_MISSION = 2


FRAME_GLOBAL_RELATIVE_ALT = 3


FRAME_GLOBAL_INT = 5


FRAME_GLOBAL_RELATIVE_ALT_INT = 6


ABSOLUTE_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})


RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})


FRAME_NAMES = {
    0: "GLOBAL",
    1: "LOCAL_NED",
    2: "MISSION",
    3: "GLOBAL_RELATIVE_ALT",
    4: "LOCAL_ENU",
    5: "GLOBAL_INT",
    6: "GLOBAL_RELATIVE_ALT_INT",
    7: "LOCAL_OFFSET_NED",
    8: "BODY_NED",
    9: "BODY_OFFSET_NED",
    10: "GLOBAL_TERRAIN_ALT",
    11: "GLOBAL_TERRAIN_ALT_INT",
    12: "BODY_FRD",
}


TERRAIN_FRAMES = frozenset({10, 11})


# Commands whose params 5..7 are a position the executor flies to (or sets home at).
POSITION_COMMANDS = frozenset(
    {
        Command.NAV_WAYPOINT,
        Command.NAV_LOITER_UNLIM,
        Command.NAV_LOITER_TURNS,
        Command.NAV_LOITER_TIME,
        Command.NAV_LAND,
        Command.NAV_TAKEOFF,
    }
)


# Commands without a position: params 5..7 unused.
NO_POSITION_COMMANDS = frozenset(
    {Command.NAV_RETURN_TO_LAUNCH, Command.DO_JUMP, Command.DO_CHANGE_SPEED}
)


# A fixed-wing take-off climbs on its runway course: its lat/lon may be left unset.
POSITION_OPTIONAL_COMMANDS = frozenset({Command.NAV_TAKEOFF})


MAX_COMMAND = 65535  # uint16 in MISSION_ITEM_INT


MAX_FRAME = 255  # uint8


MAX_LAT_DEG = 90.0


MAX_LON_DEG = 180.0


class MissionFileError(ValueError):
    """A mission file refused: ``path``, ``where`` (line or JSON field) and ``reason``."""

    def __init__(self, path: str | os.PathLike[str] | None, where: str | None, reason: str) -> None:
        """Message ``path: where: reason`` (parts that are None left out)."""
        self.path = None if path is None else str(path)
        self.where = where
        self.reason = reason
        super().__init__(": ".join(p for p in (self.path, where, reason) if p))


Home = tuple[float, float, float]  # lat [deg], lon [deg], alt MSL [m]


@dataclass(frozen=True)
class MissionFile:
    """A mission as read from or written to a file.

    ``home``: lat, lon [deg], alt MSL [m] (None: the file has none; a WPL home line at
    0, 0). ``items``: altitudes above the home [m], DO_JUMP targets as indexes into
    ``items``. ``cruise_speed_mps``: a .plan's cruiseSpeed [m/s], QGC's planning
    speed (None in WPL). ``source``: the file read (None when built in code).
    ``geofence`` / ``rally_points``: a .plan's geoFence / rallyPoints JSON objects,
    kept for writing back (None: not given, or empty).
    """

    items: tuple[MissionItem, ...]
    home: Home | None = None
    cruise_speed_mps: float | None = None
    source: Path | None = field(default=None, compare=False)
    geofence: Mapping[str, Any] | None = None
    rally_points: Mapping[str, Any] | None = None

    def local_frame(self) -> LocalFrame:
        """The home as the executor's ``LocalFrame`` (MissionFileError if no home)."""
        if self.home is None:
            raise MissionFileError(self.source, None, "the mission has no home position")
        return LocalFrame(*self.home)


def _frame_label(frame: int) -> str:
    return f"frame {frame} ({FRAME_NAMES.get(frame, 'unknown')})"


def _command_label(command: int) -> str:
    try:
        return Command(command).name
    except ValueError:
        return f"command {command}"


def _has_position(command: int, param1: float) -> bool | None:
    """True: params 5..7 are a position; False: unused; None: unknown command."""
    if command in POSITION_COMMANDS:
        return True
    if command in NO_POSITION_COMMANDS:
        return False
    if command == Command.DO_SET_HOME:
        return int(param1) != 1  # 1: here (no position), 0: the item's position
    return None


def _zero_if_nan(value: float) -> float:
    return 0.0 if math.isnan(value) else value


def item_from_raw(
    command: int,
    frame: int,
    params: Sequence[float],
    home_alt_msl_m: float | None,
    fail: Callable[[int | None, str], MissionFileError],
) -> MissionItem:
    """A MissionItem from a file's command, frame and 7 params (NaN where unset).

    ``fail(param_index, reason)`` builds the error (param_index 0..6, None: the item).
    DO_JUMP targets are left as in the file (translated by the caller).
    """
    p1, p2, p3, p4 = (_zero_if_nan(p) for p in params[:4])
    x, y, z = params[4:7]
    position = _has_position(command, p1)
    if position is False:  # RTL and DO items: no position, so any frame will do
        return MissionItem(command, 0.0, 0.0, 0.0, p1, p2, p3, p4)
    if frame in TERRAIN_FRAMES:
        raise fail(
            None,
            f"{_frame_label(frame)} is not supported: altitudes above terrain need a terrain "
            "model (use frame 3 GLOBAL_RELATIVE_ALT)",
        )
    if frame not in ABSOLUTE_FRAMES | RELATIVE_FRAMES | {FRAME_MISSION}:
        raise fail(
            None,
            f"{_frame_label(frame)} is not supported (use 3 GLOBAL_RELATIVE_ALT, "
            "0 GLOBAL or 2 MISSION)",
        )
    if frame == FRAME_MISSION:
        if position:
            raise fail(
                None,
                f"{_command_label(command)} needs a position but has {_frame_label(frame)}",
            )
        return MissionItem(
            command, _zero_if_nan(x), _zero_if_nan(y), _zero_if_nan(z), p1, p2, p3, p4
        )
    if position is None and _zero_if_nan(x) == 0.0 and _zero_if_nan(y) == 0.0:
        # a command we do not know, with no position (a DO item written in frame 0 or 3)
        return MissionItem(command, 0.0, 0.0, _zero_if_nan(z), p1, p2, p3, p4)
    # a global frame: params 5..7 are lat, lon, alt
    for index, (value, name) in enumerate(((x, "latitude"), (y, "longitude"), (z, "altitude"))):
        optional = position is None or (
            command in POSITION_OPTIONAL_COMMANDS and name != "altitude"
        )
        if math.isnan(value) and not optional:
            raise fail(4 + index, f"{name} missing (null or NaN) for {_command_label(command)}")
        if math.isinf(value):
            raise fail(4 + index, f"{name} is not finite ({value})")
    lat, lon = _zero_if_nan(x), _zero_if_nan(y)
    alt = _zero_if_nan(z)
    if abs(lat) > MAX_LAT_DEG:
        raise fail(4, f"latitude {lat} out of range [-90, 90] deg")
    if abs(lon) > MAX_LON_DEG:
        raise fail(5, f"longitude {lon} out of range [-180, 180] deg")
    if frame in ABSOLUTE_FRAMES:
        if home_alt_msl_m is None:
            raise fail(
                None,
                f"{_frame_label(frame)} gives the altitude above mean sea level and the "
                "mission has no home altitude to refer it to",
            )
        alt -= home_alt_msl_m
    return MissionItem(command, lat, lon, alt, p1, p2, p3, p4)


@dataclass(frozen=True)
class RawItem:
    """An item as a file holds it: frame, command, 7 params (home-relative alt)."""

    frame: int
    command: int
    params: tuple[float, float, float, float, float, float, float]


def raw_items(mission: MissionFile, path: str | os.PathLike[str] | None) -> Iterator[RawItem]:
    """The items for writing: checked, DO_JUMP targets as file sequence numbers."""
    count = len(mission.items)
    for index, item in enumerate(mission.items):
        where = f"item {index}"
        values = (
            item.param1,
            item.param2,
            item.param3,
            item.param4,
            item.lat_deg,
            item.lon_deg,
            item.alt_m,
        )
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            raise MissionFileError(path, where, f"non-finite value in {values}")
        if not 0 <= int(item.command) <= MAX_COMMAND or int(item.command) != item.command:
            raise MissionFileError(path, where, f"command {item.command} is not a MAV_CMD number")
        p1 = item.param1
        if item.command == Command.DO_JUMP:
            if not (0 <= p1 < count and p1 == int(p1)):
                raise MissionFileError(path, where, f"DO_JUMP to item {p1}: no such item")
            p1 = float(int(p1) + 1)  # the file counts the home as 0
        position = _has_position(int(item.command), item.param1)
        if position is None:  # a command we do not know: the reader's rule
            position = (item.lat_deg, item.lon_deg) != (0.0, 0.0)
        if position and (abs(item.lat_deg) > MAX_LAT_DEG or abs(item.lon_deg) > MAX_LON_DEG):
            raise MissionFileError(
                path, where, f"position {item.lat_deg}, {item.lon_deg} out of range"
            )
        frame = FRAME_GLOBAL_RELATIVE_ALT if position else FRAME_MISSION
        params = (
            float(p1),
            float(item.param2),
            float(item.param3),
            float(item.param4),
            float(item.lat_deg),
            float(item.lon_deg),
            float(item.alt_m),
        )
        yield RawItem(frame, int(item.command), params)


def check_home(home: Home | None, path: str | os.PathLike[str] | None) -> None:
    if home is None:
        return
    if not all(math.isfinite(v) for v in home):
        raise MissionFileError(path, "home", f"non-finite home {home}")
    if abs(home[0]) > MAX_LAT_DEG or abs(home[1]) > MAX_LON_DEG:
        raise MissionFileError(path, "home", f"home {home[0]}, {home[1]} out of range")


def replace_file(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as stream:
            stream.write(text)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_text(path: str | os.PathLike[str]) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(path, None, "no such file") from None
    except UnicodeDecodeError as error:
        raise MissionFileError(path, None, f"not UTF-8 text ({error.reason})") from None
    except OSError as error:
        raise MissionFileError(path, None, f"cannot read: {error.strerror}") from None
