"""Mission files: QGroundControl ``.plan`` (JSON) and ``QGC WPL 110`` waypoint files.

Reads and writes the two formats ground stations already use (PROTOCOL.md section 4),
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

import json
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
# MAV_AUTOPILOT_ARDUPILOTMEGA: the identity of our vehicle (PROTOCOL.md section 2);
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


# --- shared item rules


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


def _item_from_raw(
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
class _RawItem:
    """An item as a file holds it: frame, command, 7 params (home-relative alt)."""

    frame: int
    command: int
    params: tuple[float, float, float, float, float, float, float]


def _raw_items(mission: MissionFile, path: str | os.PathLike[str]) -> Iterator[_RawItem]:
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
        yield _RawItem(frame, int(item.command), params)


def _check_home(home: Home | None, path: str | os.PathLike[str]) -> None:
    if home is None:
        return
    if not all(math.isfinite(v) for v in home):
        raise MissionFileError(path, "home", f"non-finite home {home}")
    if abs(home[0]) > MAX_LAT_DEG or abs(home[1]) > MAX_LON_DEG:
        raise MissionFileError(path, "home", f"home {home[0]}, {home[1]} out of range")


def _replace_file(path: str | os.PathLike[str], text: str) -> None:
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


def _read_text(path: str | os.PathLike[str]) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(path, None, "no such file") from None
    except UnicodeDecodeError as error:
        raise MissionFileError(path, None, f"not UTF-8 text ({error.reason})") from None
    except OSError as error:
        raise MissionFileError(path, None, f"cannot read: {error.strerror}") from None


# --- QGC WPL 110


def parse_waypoints(text: str, source: str | os.PathLike[str] | None = None) -> MissionFile:
    """A MissionFile from the text of a QGC WPL 110 file (line 0: the home, MSL).

    Columns are tab-separated (any whitespace is accepted, as pymavlink does); blank
    lines and ``#`` comment lines are skipped. A home at 0, 0 means "no home".
    """
    lines = [
        (number, line.strip())
        for number, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines or lines[0][1] != WPL_HEADER:
        found = repr(lines[0][1][:40]) if lines else "an empty file"
        where = f"line {lines[0][0]}" if lines else "line 1"
        raise MissionFileError(source, where, f"expected {WPL_HEADER!r}, found {found}")
    rows = lines[1:]
    if not rows:
        raise MissionFileError(source, None, "no home line (line 0 of the mission)")
    parsed: list[tuple[int, int, int, list[float]]] = []  # line number, frame, command, params
    for expected, (number, line) in enumerate(rows):
        where = f"line {number}"
        columns = line.split()
        if len(columns) != WPL_COLUMNS:
            raise MissionFileError(
                source,
                where,
                f"expected {WPL_COLUMNS} tab-separated columns (INDEX CURRENT FRAME COMMAND "
                f"P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE), got {len(columns)}",
            )
        ints = []
        for column, name, limit in (
            (0, "INDEX", None),
            (1, "CURRENT", 1),
            (2, "FRAME", MAX_FRAME),
            (3, "COMMAND", MAX_COMMAND),
            (11, "AUTOCONTINUE", 1),
        ):
            try:
                value = int(columns[column])
            except ValueError:
                raise MissionFileError(
                    source, where, f"{name} {columns[column]!r} is not an integer"
                ) from None
            if value < 0 or (limit is not None and value > limit):
                raise MissionFileError(source, where, f"{name} {value} out of range")
            ints.append(value)
        index, _current, frame, command, _autocontinue = ints
        if index != expected:
            raise MissionFileError(
                source,
                where,
                f"INDEX {index} where {expected} was expected (indexes must "
                "run 0, 1, 2, ... without gaps)",
            )
        params = []
        for column, name in zip(range(4, 11), WPL_PARAM_NAMES, strict=True):
            try:
                params.append(float(columns[column]))
            except ValueError:
                raise MissionFileError(
                    source, where, f"{name} {columns[column]!r} is not a number"
                ) from None
        parsed.append((number, frame, command, params))

    # the home's command is NAV_WAYPOINT (or 0 from Mission Planner): a position either way
    home_number, home_frame, _, home_params = parsed[0]
    if home_frame not in ABSOLUTE_FRAMES:
        raise MissionFileError(
            source,
            f"line {home_number}",
            f"the home (index 0) must be in frame 0 (GLOBAL, MSL), not {_frame_label(home_frame)}",
        )
    lat, lon, alt = home_params[4:7]
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise MissionFileError(source, f"line {home_number}", "home position is not finite")
    if abs(lat) > MAX_LAT_DEG or abs(lon) > MAX_LON_DEG:
        raise MissionFileError(source, f"line {home_number}", f"home {lat}, {lon} out of range")
    home: Home | None = None if (lat, lon) == (0.0, 0.0) else (lat, lon, alt)

    items = []
    count = len(parsed) - 1
    for number, frame, command, params in parsed[1:]:

        def fail(param: int | None, reason: str, number: int = number) -> MissionFileError:
            column = "" if param is None else f" {WPL_PARAM_NAMES[param]}"
            return MissionFileError(source, f"line {number}{column}", reason)

        item = _item_from_raw(command, frame, params, None if home is None else home[2], fail)
        if command == Command.DO_JUMP:
            item = _jump_to_index(item, item.param1 - 1.0, count, fail)
        items.append(item)
    return MissionFile(tuple(items), home, None, None if source is None else Path(source))


def _jump_to_index(
    item: MissionItem,
    index: float,
    count: int,
    fail: Callable[[int | None, str], MissionFileError],
) -> MissionItem:
    if not (0 <= index < count and index == int(index)):
        raise fail(0, f"DO_JUMP to sequence number {item.param1:g}: no such mission item")
    return MissionItem(
        item.command, item.lat_deg, item.lon_deg, item.alt_m, float(index),
        item.param2, item.param3, item.param4,
    )  # fmt: skip


def _wpl_number(value: float) -> str:
    """A number as WPL writes it: integers bare, others with round-trip digits."""
    return str(int(value)) if value == int(value) and abs(value) < 1e15 else repr(value)


def format_waypoints(mission: MissionFile, path: str | os.PathLike[str] | None = None) -> str:
    """The QGC WPL 110 text of ``mission`` (line 0 the home, MSL; 0, 0, 0 if none)."""
    _check_home(mission.home, path)
    home = mission.home if mission.home is not None else (0.0, 0.0, 0.0)
    rows = [(0, 1, FRAME_GLOBAL, int(Command.NAV_WAYPOINT), (0.0, 0.0, 0.0, 0.0, *home))]
    for seq, raw in enumerate(_raw_items(mission, path), start=1):
        rows.append((seq, 0, raw.frame, raw.command, raw.params))
    lines = [WPL_HEADER]
    for seq, current, frame, command, params in rows:
        numbers = "\t".join(_wpl_number(float(p)) for p in params)
        lines.append(f"{seq}\t{current}\t{frame}\t{command}\t{numbers}\t1")
    return "\n".join(lines) + "\n"


def read_waypoints(path: str | os.PathLike[str]) -> MissionFile:
    """Read a QGC WPL 110 file (MissionFileError naming the file and line if bad)."""
    return parse_waypoints(_read_text(path), path)


def write_waypoints(path: str | os.PathLike[str], mission: MissionFile) -> None:
    """Write ``mission`` as a QGC WPL 110 file (tab-separated, as QGC reads it)."""
    _replace_file(path, format_waypoints(mission, path))


# --- QGC .plan


class _Plan:
    """Walks a .plan's JSON, every check naming the field path."""

    def __init__(self, source: str | os.PathLike[str] | None) -> None:
        self.source = source

    def fail(self, where: str, reason: str) -> MissionFileError:
        return MissionFileError(self.source, where, reason)

    def get(self, obj: Mapping[str, Any], key: str, where: str, kind: str) -> Any:
        """``obj[key]``, required, of JSON kind object/array/string/number/bool/int."""
        if key not in obj:
            raise self.fail(f"{where}.{key}" if where else key, f"missing {kind} field")
        return self.check(obj[key], f"{where}.{key}" if where else key, kind)

    def check(self, value: Any, where: str, kind: str) -> Any:
        ok = {
            "object": isinstance(value, dict),
            "array": isinstance(value, list),
            "string": isinstance(value, str),
            "bool": isinstance(value, bool),
            "number": isinstance(value, int | float) and not isinstance(value, bool),
            "int": isinstance(value, int | float)
            and not isinstance(value, bool)
            and float(value).is_integer(),
        }[kind]
        if not ok:
            raise self.fail(where, f"expected {'an' if kind[0] in 'aeio' else 'a'} {kind}, "
                            f"found {json.dumps(value)[:40]}")  # fmt: skip
        if kind == "number" and not math.isfinite(value):
            raise self.fail(where, f"{value} is not finite")
        return int(value) if kind == "int" else value

    def optional_number(self, obj: Mapping[str, Any], key: str, where: str) -> float | None:
        if key not in obj or obj[key] is None:
            return None
        return float(self.check(obj[key], f"{where}.{key}", "number"))


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON (write null for an unset value)")


def parse_plan(text: str, source: str | os.PathLike[str] | None = None) -> MissionFile:
    """A MissionFile from the text of a QGC .plan file (JSON, fileType "Plan", version 1)."""
    plan = _Plan(source)
    try:
        root = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise MissionFileError(
            source, f"line {error.lineno} column {error.colno}", f"bad JSON: {error.msg}"
        ) from None
    except ValueError as error:
        raise MissionFileError(source, None, f"bad JSON: {error}") from None
    if not isinstance(root, dict):
        raise plan.fail("(top level)", "expected a JSON object")
    file_type = plan.get(root, "fileType", "", "string")
    if file_type != PLAN_FILE_TYPE:
        raise plan.fail("fileType", f"{file_type!r}: not a QGC plan (expected 'Plan')")
    version = plan.get(root, "version", "", "int")
    if version != PLAN_FILE_VERSION:
        raise plan.fail(
            "version", f"plan file version {version} (only {PLAN_FILE_VERSION} is known)"
        )
    plan.get(root, "groundStation", "", "string")
    mission = plan.get(root, "mission", "", "object")
    mission_version = plan.get(mission, "version", "mission", "int")
    if mission_version != PLAN_MISSION_VERSION:
        raise plan.fail(
            "mission.version",
            f"mission version {mission_version} (only {PLAN_MISSION_VERSION} is known)",
        )
    plan.get(mission, "firmwareType", "mission", "int")
    for key in ("vehicleType", "globalPlanAltitudeMode"):
        if key in mission:
            plan.check(mission[key], f"mission.{key}", "int")
    cruise = plan.optional_number(mission, "cruiseSpeed", "mission")
    if cruise is not None and cruise <= 0.0:
        raise plan.fail("mission.cruiseSpeed", f"{cruise} m/s: a speed must be > 0")
    plan.optional_number(mission, "hoverSpeed", "mission")
    home_json = plan.get(mission, "plannedHomePosition", "mission", "array")
    if len(home_json) != 3:
        raise plan.fail(
            "mission.plannedHomePosition",
            f"expected [lat, lon, alt MSL], found {len(home_json)} values",
        )
    home = tuple(
        float(plan.check(v, f"mission.plannedHomePosition[{i}]", "number"))
        for i, v in enumerate(home_json)
    )
    if abs(home[0]) > MAX_LAT_DEG:
        raise plan.fail("mission.plannedHomePosition[0]", f"latitude {home[0]} out of range")
    if abs(home[1]) > MAX_LON_DEG:
        raise plan.fail("mission.plannedHomePosition[1]", f"longitude {home[1]} out of range")

    entries = []  # (where, SimpleItem json)
    items_json = plan.get(mission, "items", "mission", "array")
    for index, entry in enumerate(items_json):
        where = f"mission.items[{index}]"
        plan.check(entry, where, "object")
        kind = plan.get(entry, "type", where, "string")
        if kind == "SimpleItem":
            entries.append((where, entry))
        elif kind == "ComplexItem":
            entries.extend(_complex_item_entries(plan, entry, where))
        else:
            raise plan.fail(f"{where}.type", f"{kind!r}: expected 'SimpleItem' or 'ComplexItem'")

    items: list[MissionItem] = []
    jumps: list[tuple[int, str]] = []  # item index, where
    seq_of_jump_id: dict[int, int] = {}
    for seq, (where, entry) in enumerate(entries):
        item, jump_id = _simple_item(plan, entry, where, home[2])
        jump_id = seq + 1 if jump_id is None else jump_id
        seq_of_jump_id[jump_id] = -1 if jump_id in seq_of_jump_id else seq  # -1: ambiguous
        if item.command == Command.DO_JUMP:
            jumps.append((seq, where))
        items.append(item)
    for seq, where in jumps:
        item = items[seq]
        target = seq_of_jump_id.get(int(item.param1)) if item.param1 == int(item.param1) else None
        if target is None or target < 0:
            reason = "no item has" if target is None else "more than one item has"
            raise plan.fail(
                f"{where}.params[0]", f"DO_JUMP to doJumpId {item.param1:g}: {reason} it"
            )
        items[seq] = MissionItem(
            item.command, item.lat_deg, item.lon_deg, item.alt_m, float(target),
            item.param2, item.param3, item.param4,
        )  # fmt: skip

    extras = {}
    for key, empty in (("geoFence", EMPTY_GEOFENCE), ("rallyPoints", EMPTY_RALLY_POINTS)):
        if key in root and plan.check(root[key], key, "object") != empty:
            extras[key] = root[key]  # kept only when it holds something
    return MissionFile(
        tuple(items),
        (home[0], home[1], home[2]),
        cruise,
        None if source is None else Path(source),
        extras.get("geoFence"),
        extras.get("rallyPoints"),
    )


def _complex_item_entries(
    plan: _Plan, entry: Mapping[str, Any], where: str
) -> list[tuple[str, Mapping[str, Any]]]:
    """The SimpleItems QGC saved inside a survey-like ComplexItem (refused without them)."""
    name = entry.get("complexItemType", "?")
    transect = entry.get("TransectStyleComplexItem")
    if not isinstance(transect, dict) or not isinstance(transect.get("Items"), list):
        raise plan.fail(
            where,
            f"ComplexItem {name!r} is not supported: it carries no TransectStyleComplexItem."
            "Items to fly (QGC generates them at upload); replace it with simple items",
        )
    inner = f"{where}.TransectStyleComplexItem.Items"
    entries = []
    for index, sub in enumerate(transect["Items"]):
        sub_where = f"{inner}[{index}]"
        plan.check(sub, sub_where, "object")
        kind = plan.get(sub, "type", sub_where, "string")
        if kind != "SimpleItem":
            raise plan.fail(
                f"{sub_where}.type", f"{kind!r} inside a ComplexItem (expected 'SimpleItem')"
            )
        entries.append((sub_where, sub))
    return entries


def _simple_item(
    plan: _Plan, entry: Mapping[str, Any], where: str, home_alt_msl_m: float
) -> tuple[MissionItem, int | None]:
    """One SimpleItem: the MissionItem (DO_JUMP param1 still a doJumpId) and its doJumpId."""
    command = plan.get(entry, "command", where, "int")
    if not 0 <= command <= MAX_COMMAND:
        raise plan.fail(f"{where}.command", f"{command} is not a MAV_CMD number")
    frame = plan.get(entry, "frame", where, "int")
    if not 0 <= frame <= MAX_FRAME:
        raise plan.fail(f"{where}.frame", f"{frame} is not a MAV_FRAME number")
    plan.get(entry, "autoContinue", where, "bool")
    jump_id = None
    if "doJumpId" in entry:
        jump_id = plan.check(entry["doJumpId"], f"{where}.doJumpId", "int")
    params_json = plan.get(entry, "params", where, "array")
    if len(params_json) != PLAN_PARAM_COUNT:
        raise plan.fail(f"{where}.params", f"expected 7 values, found {len(params_json)}")
    params = [
        math.nan if value is None else float(plan.check(value, f"{where}.params[{i}]", "number"))
        for i, value in enumerate(params_json)
    ]
    altitude_keys = ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain")
    present = [key for key in altitude_keys if key in entry]
    if present and len(present) != len(altitude_keys):
        missing = ", ".join(key for key in altitude_keys if key not in entry)
        raise plan.fail(
            where, f"{', '.join(present)} given without {missing} (QGC wants all three)"
        )

    def fail(param: int | None, reason: str) -> MissionFileError:
        return plan.fail(where if param is None else f"{where}.params[{param}]", reason)

    return _item_from_raw(command, frame, params, home_alt_msl_m, fail), jump_id


def plan_json(mission: MissionFile, path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The .plan JSON object of ``mission`` (QGC's layout; needs a home)."""
    if mission.home is None:
        raise MissionFileError(path, "home", "a .plan needs a home (plannedHomePosition)")
    _check_home(mission.home, path)
    items = []
    for seq, raw in enumerate(_raw_items(mission, path), start=1):
        entry: dict[str, Any] = {}
        if raw.frame != FRAME_MISSION:  # QGC saves the altitude data with a position
            entry["AMSLAltAboveTerrain"] = None
            entry["Altitude"] = raw.params[6]
            entry["AltitudeMode"] = QGC_ALTITUDE_MODE_RELATIVE
        entry.update(
            {
                "autoContinue": True,
                "command": raw.command,
                "doJumpId": seq,
                "frame": raw.frame,
                "params": list(raw.params),
                "type": "SimpleItem",
            }
        )
        items.append(entry)
    mission_json: dict[str, Any] = {"cruiseSpeed": mission.cruise_speed_mps}
    if mission.cruise_speed_mps is None:
        del mission_json["cruiseSpeed"]
    mission_json.update(
        {
            "firmwareType": FIRMWARE_TYPE_ARDUPILOT,
            "globalPlanAltitudeMode": QGC_ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": QGC_DEFAULT_HOVER_SPEED_MPS,
            "items": items,
            "plannedHomePosition": list(mission.home),
            "vehicleType": VEHICLE_TYPE_FIXED_WING,
            "version": PLAN_MISSION_VERSION,
        }
    )
    return {
        "fileType": PLAN_FILE_TYPE,
        "geoFence": dict(mission.geofence if mission.geofence is not None else EMPTY_GEOFENCE),
        "groundStation": GROUND_STATION,
        "mission": mission_json,
        "rallyPoints": dict(
            mission.rally_points if mission.rally_points is not None else EMPTY_RALLY_POINTS
        ),
        "version": PLAN_FILE_VERSION,
    }


def format_plan(mission: MissionFile, path: str | os.PathLike[str] | None = None) -> str:
    """The .plan text of ``mission`` (JSON, 4-space indent as QGC writes it)."""
    return json.dumps(plan_json(mission, path), indent=4, allow_nan=False) + "\n"


def read_plan(path: str | os.PathLike[str]) -> MissionFile:
    """Read a QGC .plan (MissionFileError naming the file and JSON field if bad)."""
    return parse_plan(_read_text(path), path)


def write_plan(path: str | os.PathLike[str], mission: MissionFile) -> None:
    """Write ``mission`` as a QGC .plan (needs ``mission.home``)."""
    _replace_file(path, format_plan(mission, path))


# --- either format

PLAN_SUFFIXES = frozenset({".plan"})
WAYPOINTS_SUFFIXES = frozenset({".waypoints", ".txt", ".wpl"})


def load_mission(path: str | os.PathLike[str]) -> MissionFile:
    """Read a .plan or a QGC WPL file, by suffix, else by content."""
    suffix = Path(path).suffix.lower()
    text = _read_text(path)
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
