"""QGroundControl ``.plan`` files (JSON): parse, format, read, write.

The mission, its geofence and rally points (kept as they are), and QGC survey
``ComplexItem``s expanded from the items QGC saves with them. The rules of
``sitl.autopilot.mission.files``.
"""

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sitl import json_input
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.mission_file import (
    EMPTY_GEOFENCE,
    EMPTY_RALLY_POINTS,
    FIRMWARE_TYPE_ARDUPILOT,
    FRAME_MISSION,
    GROUND_STATION,
    MAX_COMMAND,
    MAX_FRAME,
    MAX_LAT_DEG,
    MAX_LON_DEG,
    PLAN_FILE_TYPE,
    PLAN_FILE_VERSION,
    PLAN_MISSION_VERSION,
    PLAN_PARAM_COUNT,
    QGC_ALTITUDE_MODE_RELATIVE,
    QGC_DEFAULT_HOVER_SPEED_MPS,
    VEHICLE_TYPE_FIXED_WING,
    MissionFile,
    MissionFileError,
    check_home,
    item_from_raw,
    raw_items,
    read_text,
    replace_file,
)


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
                            f"found {json_input.shown(value, as_json=True)}")  # fmt: skip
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
        root = json_input.loads(text, parse_constant=_reject_constant)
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

    return item_from_raw(command, frame, params, home_alt_msl_m, fail), jump_id


def plan_json(mission: MissionFile, path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The .plan JSON object of ``mission`` (QGC's layout; needs a home)."""
    if mission.home is None:
        raise MissionFileError(path, "home", "a .plan needs a home (plannedHomePosition)")
    check_home(mission.home, path)
    items = []
    for seq, raw in enumerate(raw_items(mission, path), start=1):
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
    return parse_plan(read_text(path), path)


def write_plan(path: str | os.PathLike[str], mission: MissionFile) -> None:
    """Write ``mission`` as a QGC .plan (needs ``mission.home``)."""
    replace_file(path, format_plan(mission, path))
