"""``QGC WPL 110`` waypoint files (MAVProxy, Mission Planner): parse, format, read, write.

Line 0 is the home; the columns are INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 X/LAT
Y/LON Z/ALT AUTOCONTINUE (tab separated). The rules of ``sitl.autopilot.mission.files``.
"""

import math
import os
from collections.abc import Callable
from pathlib import Path

from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.mission_file import (
    ABSOLUTE_FRAMES,
    FRAME_GLOBAL,
    MAX_COMMAND,
    MAX_FRAME,
    MAX_LAT_DEG,
    MAX_LON_DEG,
    WPL_COLUMNS,
    WPL_HEADER,
    WPL_PARAM_NAMES,
    Home,
    MissionFile,
    MissionFileError,
    _frame_label,
    check_home,
    item_from_raw,
    raw_items,
    read_text,
    replace_file,
)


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

        item = item_from_raw(command, frame, params, None if home is None else home[2], fail)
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
    check_home(mission.home, path)
    home = mission.home if mission.home is not None else (0.0, 0.0, 0.0)
    rows = [(0, 1, FRAME_GLOBAL, int(Command.NAV_WAYPOINT), (0.0, 0.0, 0.0, 0.0, *home))]
    for seq, raw in enumerate(raw_items(mission, path), start=1):
        rows.append((seq, 0, raw.frame, raw.command, raw.params))
    lines = [WPL_HEADER]
    for seq, current, frame, command, params in rows:
        numbers = "\t".join(_wpl_number(float(p)) for p in params)
        lines.append(f"{seq}\t{current}\t{frame}\t{command}\t{numbers}\t1")
    return "\n".join(lines) + "\n"


def read_waypoints(path: str | os.PathLike[str]) -> MissionFile:
    """Read a QGC WPL 110 file (MissionFileError naming the file and line if bad)."""
    return parse_waypoints(read_text(path), path)


def write_waypoints(path: str | os.PathLike[str], mission: MissionFile) -> None:
    """Write ``mission`` as a QGC WPL 110 file (tab-separated, as QGC reads it)."""
    replace_file(path, format_waypoints(mission, path))
