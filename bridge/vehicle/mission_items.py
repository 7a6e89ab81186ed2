"""Mission items on the wire: frames, the checks an upload passes, the autopilot's items.

``WireItem`` is a MISSION_ITEM(_INT) as sent (degrees or degE7 by message, metres,
the frame's altitude reference); ``check_item`` refuses what the autopilot cannot fly
with the MAV_MISSION_* result that says why (``MissionRefusedError``); ``to_mission_item``
and ``from_mission_item`` convert to and from the executor's ``MissionItem`` (SI,
altitude above home).
"""

import math
from dataclasses import dataclass
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.units import int32
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.mission_file import POSITION_COMMANDS as FILE_POSITION_COMMANDS
from sitl.autopilot.mission.mission_file import POSITION_OPTIONAL_COMMANDS
from sitl.autopilot.params import AutopilotParams
from sitl.geodesy import LocalFrame

# The most items one mission may have (NO_SPACE beyond): ArduPilot's storage without
# an SD card holds 724 items on a Pixhawk 1; we take a round number below it.
# Altitudes beyond this [m] (above home or MSL) are refused: no aircraft here flies there.
MAX_ALTITUDE_M = 100_000.0
DEGE7 = 1.0e7
TYPE_MISSION = mavlink.MAV_MISSION_TYPE_MISSION
TYPE_FENCE = mavlink.MAV_MISSION_TYPE_FENCE
TYPE_RALLY = mavlink.MAV_MISSION_TYPE_RALLY
TYPE_ALL = mavlink.MAV_MISSION_TYPE_ALL
EMPTY_TYPES = frozenset({TYPE_FENCE, TYPE_RALLY})

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL  # 0: alt MSL
FRAME_MISSION = mavlink.MAV_FRAME_MISSION  # 2: no position
FRAME_GLOBAL_RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT  # 3: alt above home
FRAME_GLOBAL_INT = mavlink.MAV_FRAME_GLOBAL_INT  # 5
FRAME_GLOBAL_RELATIVE_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT  # 6
ABSOLUTE_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE, FRAME_GLOBAL_RELATIVE_INT})
GLOBAL_FRAMES = ABSOLUTE_FRAMES | RELATIVE_FRAMES

# Commands the autopilot flies (sitl.autopilot.mission.executor.Command), and those
# whose params 5..7 must be a position: the mission files' rule, less the take-off,
# whose position is optional (a fixed wing climbs on its runway course).
SUPPORTED_COMMANDS = frozenset(int(c) for c in Command)
POSITION_COMMANDS = FILE_POSITION_COMMANDS - POSITION_OPTIONAL_COMMANDS
SPEED_NO_CHANGE = -1.0  # DO_CHANGE_SPEED param2 = -1: keep the speed (MAVLink common.xml)
GUIDED_CURRENT = 2  # MISSION_ITEM(_INT).current = 2: a guided-mode target (ArduPilot)
ALTITUDE_CURRENT = 3  # current = 3: change the altitude only (ArduPilot)


@dataclass(frozen=True)
class WireItem:
    """A mission item as on the wire, positions in degrees (float) and metres."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: float  # latitude [deg] in a global frame, else the raw param5
    y: float  # longitude [deg] in a global frame, else the raw param6
    z: float  # altitude [m] (frame's reference) or param7
    mission_type: int = TYPE_MISSION

    @classmethod
    def of(cls, message: Any) -> "WireItem":
        """From a MISSION_ITEM_INT (degE7) or MISSION_ITEM (float degrees)."""
        is_int = message.get_type() == "MISSION_ITEM_INT"
        scale = DEGE7 if is_int and message.frame in GLOBAL_FRAMES else 1.0
        return cls(
            seq=message.seq,
            frame=message.frame,
            command=message.command,
            current=message.current,
            autocontinue=message.autocontinue,
            param1=message.param1,
            param2=message.param2,
            param3=message.param3,
            param4=message.param4,
            x=message.x / scale,
            y=message.y / scale,
            z=message.z,
            mission_type=getattr(message, "mission_type", TYPE_MISSION),
        )

    def message(self, target: tuple[int, int], as_int: bool) -> Any:
        """The MISSION_ITEM_INT (or MISSION_ITEM) for ``target`` (system, component)."""
        if as_int:
            scale = DEGE7 if self.frame in GLOBAL_FRAMES else 1.0
            return mavlink.MAVLink_mission_item_int_message(
                target[0],
                target[1],
                self.seq,
                self.frame,
                self.command,
                self.current,
                self.autocontinue,
                self.param1,
                self.param2,
                self.param3,
                self.param4,
                int32(self.x * scale),
                int32(self.y * scale),
                self.z,
                self.mission_type,
            )
        return mavlink.MAVLink_mission_item_message(
            target[0],
            target[1],
            self.seq,
            self.frame,
            self.command,
            self.current,
            self.autocontinue,
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.x,
            self.y,
            self.z,
            self.mission_type,
        )


class MissionRefusedError(ValueError):
    """An item (or count) the vehicle refuses: the MAV_MISSION_RESULT and why."""

    def __init__(self, result: int, reason: str) -> None:
        """``result``: MAV_MISSION_*; ``reason``: for the STATUSTEXT."""
        super().__init__(reason)
        self.result = result


def check_position(item: WireItem, where: str, latlon: bool = True) -> None:
    """Refuse a position out of range (MissionRefusedError, INVALID_PARAM5_X, 6_Y or 7).

    Latitude x [deg] and longitude y [deg] unless not ``latlon``; altitude z [m].
    """
    if latlon:
        if not (math.isfinite(item.x) and -90.0 <= item.x <= 90.0):
            raise MissionRefusedError(
                mavlink.MAV_MISSION_INVALID_PARAM5_X, f"{where}: latitude {item.x} not in [-90, 90]"
            )
        if not (math.isfinite(item.y) and -180.0 <= item.y <= 180.0):
            raise MissionRefusedError(
                mavlink.MAV_MISSION_INVALID_PARAM6_Y,
                f"{where}: longitude {item.y} not in [-180, 180]",
            )
    if not (math.isfinite(item.z) and abs(item.z) <= MAX_ALTITUDE_M):
        raise MissionRefusedError(
            mavlink.MAV_MISSION_INVALID_PARAM7,
            f"{where}: altitude {item.z} not within +-{MAX_ALTITUDE_M:.0f} m",
        )


def _has_position(item: WireItem) -> bool:
    """Whether params 5..7 are a position the executor flies to (or sets home at)."""
    return item.command in POSITION_COMMANDS or (
        item.command == Command.DO_SET_HOME and item.param1 != 1.0
    )


def check_item(item: WireItem, count: int, params: AutopilotParams | None = None) -> None:
    """Refuse an item the autopilot cannot fly (MissionRefusedError with the matching result).

    ``params``: the autopilot's, for DO_CHANGE_SPEED's airspeed range (the check of the
    command, ``AutopilotParams.airspeed_refusal``); None: only a finite speed is checked.
    """
    where = f"item {item.seq}"
    if item.command not in SUPPORTED_COMMANDS:
        raise MissionRefusedError(
            mavlink.MAV_MISSION_UNSUPPORTED, f"{where}: command {item.command} not supported"
        )
    has_position = _has_position(item)
    needs_global = has_position or item.command == Command.NAV_TAKEOFF
    allowed = GLOBAL_FRAMES if needs_global else GLOBAL_FRAMES | {FRAME_MISSION}
    if item.frame not in allowed:
        raise MissionRefusedError(
            mavlink.MAV_MISSION_UNSUPPORTED_FRAME,
            f"{where}: frame {item.frame} not supported for command {item.command}",
        )
    if needs_global:
        check_position(item, where, latlon=has_position)
    if item.command == Command.DO_JUMP and not (
        math.isfinite(item.param1) and 0 <= item.param1 < count
    ):
        raise MissionRefusedError(
            mavlink.MAV_MISSION_INVALID_PARAM1, f"{where}: DO_JUMP to {item.param1}: no such item"
        )
    if item.command == Command.DO_CHANGE_SPEED:
        speed = item.param2
        refusal = None if math.isfinite(speed) else f"speed {speed}"
        if refusal is None and params is not None and speed != SPEED_NO_CHANGE:
            refusal = params.airspeed_refusal(speed)
        if refusal is not None:
            raise MissionRefusedError(mavlink.MAV_MISSION_INVALID_PARAM2, f"{where}: {refusal}")


def _finite_or(value: float, default: float = 0.0) -> float:
    return value if math.isfinite(value) else default


def to_mission_item(item: WireItem, home: LocalFrame, offset: int) -> MissionItem:
    """A checked WireItem as the autopilot's MissionItem (alt above home [m], SI)."""
    alt = _finite_or(item.z)
    if item.frame in ABSOLUTE_FRAMES:
        alt -= home.alt_msl_m
    param1 = _finite_or(item.param1)
    if item.command == Command.DO_JUMP:
        param1 -= offset
    # params 5..7 of a command without a position are not one (read as 0, as the
    # mission files read them): a take-off's position is optional, kept when given
    positioned = item.frame in GLOBAL_FRAMES and (
        _has_position(item) or item.command == Command.NAV_TAKEOFF
    )
    return MissionItem(
        command=item.command,
        lat_deg=item.x if positioned else 0.0,
        lon_deg=item.y if positioned else 0.0,
        alt_m=alt if positioned else 0.0,
        param1=param1,
        param2=_finite_or(item.param2),
        param3=_finite_or(item.param3),
        param4=_finite_or(item.param4),
    )


def from_mission_item(seq: int, item: MissionItem, offset: int) -> WireItem:
    """The autopilot's MissionItem on the wire (frame GLOBAL_RELATIVE_ALT_INT or MISSION)."""
    positioned = item.command in POSITION_COMMANDS or item.command in (
        Command.NAV_TAKEOFF,
        Command.DO_SET_HOME,
    )
    param1 = item.param1 + offset if item.command == Command.DO_JUMP else item.param1
    return WireItem(
        seq=seq,
        frame=FRAME_GLOBAL_RELATIVE_INT if positioned else FRAME_MISSION,
        command=int(item.command),
        current=0,
        autocontinue=1,
        param1=param1,
        param2=item.param2,
        param3=item.param3,
        param4=item.param4,
        x=item.lat_deg if positioned else 0.0,
        y=item.lon_deg if positioned else 0.0,
        z=item.alt_m if positioned else 0.0,
    )


def home_item(home: LocalFrame) -> WireItem:
    """Seq 0 of an ArduPilot mission: home, NAV_WAYPOINT in MAV_FRAME_GLOBAL (alt MSL)."""
    return WireItem(
        0,
        FRAME_GLOBAL,
        int(Command.NAV_WAYPOINT),
        0,
        1,
        0.0,
        0.0,
        0.0,
        0.0,
        home.lat_deg,
        home.lon_deg,
        home.alt_msl_m,
    )
