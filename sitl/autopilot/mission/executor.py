"""Mission items and the executor that sequences them.

Items carry MAVLink MAV_CMD numbers (common.xml) and their parameters in SI
(lat/lon [deg], alt [m] above the home); the integer wire units stay in bridge/.
The executor turns the current item into a ``NavTarget`` for the guidance and
records what happened as ``MissionEvent``s: an item started, a waypoint reached
(with the time and the distance), a DO_JUMP taken, a speed or home changed, and a
command it cannot fly skipped with a warning. It never raises on a mission's
content; a mission that ends, or loops through DO items without a NAV item, ends
with a "complete" or a "warning" event and no target (the autopilot then returns
to launch, as ArduPlane does at the end of a mission).

Parameters as MAVLink defines them:

| command              | param1            | param2          | param3                     |
|----------------------|-------------------|-----------------|----------------------------|
| NAV_WAYPOINT 16      | hold [s]          | accept radius [m] | -                        |
| NAV_LOITER_UNLIM 17  | -                 | -               | radius [m], < 0 ccw        |
| NAV_LOITER_TURNS 18  | turns             | -               | radius [m], < 0 ccw        |
| NAV_LOITER_TIME 19   | time [s]          | -               | radius [m], < 0 ccw        |
| NAV_RETURN_TO_LAUNCH 20 | -              | -               | -                          |
| NAV_LAND 21          | -                 | -               | -  (flown by landing.py)   |
| NAV_TAKEOFF 22       | pitch [deg]       | -               | -                          |
| DO_JUMP 177          | target item index | repeat count (-1 forever) | -                |
| DO_CHANGE_SPEED 178  | 0 airspeed, 1 ground speed | speed [m/s] (-1: no change) | -  |
| DO_SET_HOME 179      | 1: here, 0: the item's position | - | -                       |
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum, IntEnum
from typing import NamedTuple

from sitl.autopilot.control.guidance import Vector2
from sitl.geodesy import LocalFrame


class Command(IntEnum):
    """MAV_CMD numbers (MAVLink common.xml) the executor knows."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179


NAV_COMMANDS = frozenset(
    {
        Command.NAV_WAYPOINT,
        Command.NAV_LOITER_UNLIM,
        Command.NAV_LOITER_TURNS,
        Command.NAV_LOITER_TIME,
        Command.NAV_RETURN_TO_LAUNCH,
        Command.NAV_LAND,
        Command.NAV_TAKEOFF,
    }
)
# A loiter counts its time and turns once within this distance [m] of its circle.
LOITER_ON_CIRCLE_TOLERANCE_M = 50.0
# A take-off is done this close [m] below its altitude (ArduPlane: within 5 m).
TAKEOFF_ALT_TOLERANCE_M = 5.0
# DO items taken in one update before the mission is called a loop without NAV items.
MAX_DO_ITEMS_PER_UPDATE = 100


@dataclass(frozen=True)
class MissionItem:
    """One mission item: a MAV_CMD number, a position (alt above home [m]) and params."""

    command: int
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0

    @classmethod
    def waypoint(
        cls, lat_deg: float, lon_deg: float, alt_m: float, **params: float
    ) -> "MissionItem":
        """A NAV_WAYPOINT at (lat, lon [deg], alt [m above home])."""
        return cls(Command.NAV_WAYPOINT, lat_deg, lon_deg, alt_m, **params)


class NavKind(Enum):
    """What the lateral guidance is asked to fly."""

    LEG = "leg"  # a straight leg from start to target
    LOITER = "loiter"  # a circle about the target
    COURSE = "course"  # hold a ground course (a take-off climb)
    LAND = "land"  # a landing at the target along the leg from start (glide slope, flare)


@dataclass(frozen=True)
class NavTarget:
    """What to fly now: local north/east [m], altitude above home [m], radii [m]."""

    kind: NavKind
    target_ne_m: Vector2
    alt_rel_m: float
    start_ne_m: Vector2 | None = None  # LEG and LAND only
    radius_m: float = 0.0  # acceptance (LEG) or circle (LOITER) radius
    direction: int = 1  # LOITER: +1 clockwise, -1 counter-clockwise
    course_rad: float = 0.0  # COURSE only
    seq: int | None = None  # the mission item index (None: not from the mission)


@dataclass(frozen=True)
class MissionEvent:
    """Something the mission did at ``time_s`` [s]: kind, item index, command, message."""

    time_s: float
    kind: str  # started, reached, passed, jump, speed, home, warning, rtl, landed, complete
    seq: int | None
    command: int | None
    message: str
    numbers: dict[str, float] = field(default_factory=dict)


class NavPosition(NamedTuple):
    """Where the aircraft is: local north/east [m], altitude above home [m], ground course.

    (A named tuple: the autopilot builds one every step.)
    """

    north_m: float
    east_m: float
    alt_rel_m: float
    course_rad: float

    @property
    def ne(self) -> Vector2:
        """(north, east) [m]."""
        return self.north_m, self.east_m


class MissionExecutor:
    """Sequences mission items; ``update`` gives the NavTarget of the current one."""

    def __init__(
        self,
        items: Sequence[MissionItem],
        frame: LocalFrame,
        acceptance_radius_m: float,
        loiter_radius_m: float,
    ) -> None:
        """Start before item 0 (the first update starts it) around the home ``frame``."""
        self.items = tuple(items)
        self.frame = frame
        self.acceptance_radius_m = acceptance_radius_m
        self.loiter_radius_m = loiter_radius_m
        self.events: list[MissionEvent] = []
        self.current: int | None = None  # index of the current NAV item
        self.complete = False
        self.airspeed_cmd_mps: float | None = None  # set by DO_CHANGE_SPEED
        self._next = 0
        self._jumps_done: dict[int, int] = {}
        self._target: NavTarget | None = None
        self._previous_ne: Vector2 | None = None  # the last NAV point: the next leg's start
        self._arrived_s: float | None = None  # a loiter's or hold's start on its circle
        self._turned_rad = 0.0
        self._last_bearing: float | None = None

    @property
    def target(self) -> NavTarget | None:
        """The current NavTarget (None before the start and after the end)."""
        return self._target

    def _event(
        self, time_s: float, kind: str, seq: int | None, message: str, **numbers: float
    ) -> None:
        command = None if seq is None else int(self.items[seq].command)
        self.events.append(MissionEvent(time_s, kind, seq, command, message, numbers))

    def set_current(self, seq: int, time_s: float, position: NavPosition) -> None:
        """Go to item ``seq`` now (MISSION_SET_CURRENT); out of range ends the mission."""
        self._next = seq
        self._advance(time_s, position)

    def update(self, time_s: float, position: NavPosition) -> NavTarget | None:
        """The target to fly; moves on when the current item is done (events recorded)."""
        if self.complete:
            return None
        if self.current is None or self._done(time_s, position):
            self._advance(time_s, position)
        return self._target

    def land_complete(self, time_s: float, position: NavPosition) -> None:
        """The current NAV_LAND is done (stopped on the runway): record it, go on."""
        if self.current is None or self.items[self.current].command != Command.NAV_LAND:
            return
        self._previous_ne = position.ne
        self._event(time_s, "landed", self.current, "landed and stopped")
        self._advance(time_s, position)

    # --- sequencing
    def _advance(self, time_s: float, position: NavPosition) -> None:
        """Run DO items from ``_next`` up to the next NAV item and start it."""
        for _ in range(MAX_DO_ITEMS_PER_UPDATE):
            if self._next >= len(self.items):
                self._finish(time_s, "complete", "mission complete")
                return
            seq = self._next
            item = self.items[seq]
            self._next = seq + 1
            if item.command in NAV_COMMANDS:
                self._start(seq, time_s, position)
                return
            self._do(seq, time_s, position)
        self._finish(time_s, "warning", "mission loops through DO items without a NAV item")

    def _finish(self, time_s: float, kind: str, message: str) -> None:
        self.complete = True
        self.current = None
        self._target = None
        self._event(time_s, kind, None, message)

    def _do(self, seq: int, time_s: float, position: NavPosition) -> None:
        """Carry out a DO item (or skip an unknown one with a warning)."""
        item = self.items[seq]
        if item.command == Command.DO_JUMP:
            target, repeats = int(item.param1), int(item.param2)
            done = self._jumps_done.get(seq, 0)
            if not 0 <= target < len(self.items):
                self._event(time_s, "warning", seq, f"DO_JUMP to {target}: no such item, skipped")
            elif repeats < 0 or done < repeats:
                self._jumps_done[seq] = done + 1
                self._next = target
                self._event(time_s, "jump", seq, f"jump to item {target} ({done + 1}/{repeats})")
        elif item.command == Command.DO_CHANGE_SPEED:
            if int(item.param1) != 0:
                self._event(time_s, "warning", seq, "DO_CHANGE_SPEED: only airspeed, skipped")
            elif item.param2 > 0.0:
                self.airspeed_cmd_mps = item.param2
                self._event(
                    time_s,
                    "speed",
                    seq,
                    f"airspeed {item.param2:.1f} m/s",
                    airspeed_mps=item.param2,
                )
        elif item.command == Command.DO_SET_HOME:
            if int(item.param1) == 1:
                lat, lon = self.frame.to_geodetic(*position.ne)
                alt = self.frame.alt_msl_m + position.alt_rel_m
            else:
                lat, lon, alt = item.lat_deg, item.lon_deg, self.frame.alt_msl_m + item.alt_m
            self.frame = LocalFrame(lat, lon, alt)
            self._event(
                time_s,
                "home",
                seq,
                f"home {lat:.6f}, {lon:.6f}, {alt:.1f} m",
                lat_deg=lat,
                lon_deg=lon,
                alt_msl_m=alt,
            )
        else:
            self._event(time_s, "warning", seq, f"unknown command {item.command} skipped")

    def _radius_and_direction(self, item: MissionItem) -> tuple[float, int]:
        radius = abs(item.param3) if item.param3 != 0.0 else self.loiter_radius_m
        return radius, (-1 if item.param3 < 0.0 else 1)

    def _start(self, seq: int, time_s: float, position: NavPosition) -> None:
        """Make item ``seq`` (a NAV item) current and build its target."""
        item = self.items[seq]
        start = self._previous_ne if self._previous_ne is not None else position.ne
        self.current = seq
        self._arrived_s = None
        self._turned_rad = 0.0
        self._last_bearing = None
        command = item.command
        if command == Command.NAV_RETURN_TO_LAUNCH:
            self._target = NavTarget(
                NavKind.LOITER,
                (0.0, 0.0),
                position.alt_rel_m,
                radius_m=self.loiter_radius_m,
                seq=seq,
            )
            self._event(time_s, "rtl", seq, "return to launch")
            return
        point = self.frame.to_ne(item.lat_deg, item.lon_deg)
        if command == Command.NAV_TAKEOFF:
            self._target = NavTarget(
                NavKind.COURSE, position.ne, item.alt_m, course_rad=position.course_rad, seq=seq
            )
        elif command == Command.NAV_WAYPOINT:
            radius = item.param2 if item.param2 > 0.0 else self.acceptance_radius_m
            self._target = NavTarget(
                NavKind.LEG, point, item.alt_m, start_ne_m=start, radius_m=radius, seq=seq
            )
        elif command == Command.NAV_LAND:
            # the field's height (the item's altitude is the ground's, 0 above home)
            self._target = NavTarget(
                NavKind.LAND, point, 0.0, start_ne_m=start, radius_m=0.0, seq=seq
            )
        else:
            radius, direction = self._radius_and_direction(item)
            self._target = NavTarget(
                NavKind.LOITER, point, item.alt_m, radius_m=radius, direction=direction, seq=seq
            )
        self._event(time_s, "started", seq, f"item {seq} command {int(command)} started")

    # --- completion
    def _done(self, time_s: float, position: NavPosition) -> bool:
        """Whether the current item is done (events recorded when it is)."""
        target = self._target
        assert target is not None and self.current is not None
        item = self.items[self.current]
        seq = self.current
        if target.kind is NavKind.LAND:
            return False  # done when the autopilot says it has stopped (land_complete)
        if target.kind is NavKind.COURSE:
            if position.alt_rel_m >= target.alt_rel_m - TAKEOFF_ALT_TOLERANCE_M:
                self._previous_ne = position.ne
                self._event(
                    time_s,
                    "reached",
                    seq,
                    "take-off altitude reached",
                    alt_rel_m=position.alt_rel_m,
                )
                return True
            return False
        dn = position.north_m - target.target_ne_m[0]
        de = position.east_m - target.target_ne_m[1]
        distance = math.hypot(dn, de)
        if target.kind is NavKind.LEG:
            return self._leg_done(time_s, position, target, item, distance)
        return self._loiter_done(time_s, target, item, distance, math.atan2(de, dn))

    def _leg_done(
        self,
        time_s: float,
        position: NavPosition,
        target: NavTarget,
        item: MissionItem,
        distance: float,
    ) -> bool:
        seq = self.current
        if self._arrived_s is None:
            passed = False
            if target.start_ne_m is not None:
                leg = (
                    target.target_ne_m[0] - target.start_ne_m[0],
                    target.target_ne_m[1] - target.start_ne_m[1],
                )
                beyond = (position.north_m - target.target_ne_m[0]) * leg[0] + (
                    position.east_m - target.target_ne_m[1]
                ) * leg[1]
                passed = math.hypot(*leg) > 1e-3 and beyond > 0.0  # over the finish line
            if distance > target.radius_m and not passed:
                return False
            kind = "reached" if distance <= target.radius_m else "passed"
            self._event(
                time_s, kind, seq, f"waypoint {seq} {kind} at {distance:.1f} m", distance_m=distance
            )
            self._arrived_s = time_s
            self._previous_ne = target.target_ne_m
        hold = item.param1 if item.command == Command.NAV_WAYPOINT else 0.0
        return time_s - self._arrived_s >= hold

    def _loiter_done(
        self, time_s: float, target: NavTarget, item: MissionItem, distance: float, bearing: float
    ) -> bool:
        seq = self.current
        if self._arrived_s is None:
            if abs(distance - target.radius_m) > LOITER_ON_CIRCLE_TOLERANCE_M:
                return False
            self._arrived_s = time_s
            self._last_bearing = bearing
            self._previous_ne = target.target_ne_m
            self._event(time_s, "reached", seq, f"loiter {seq} circle reached", distance_m=distance)
        assert self._last_bearing is not None
        step = (bearing - self._last_bearing + math.pi) % (2.0 * math.pi) - math.pi
        self._turned_rad += step * target.direction
        self._last_bearing = bearing
        if item.command == Command.NAV_LOITER_TIME:
            return time_s - self._arrived_s >= item.param1
        if item.command == Command.NAV_LOITER_TURNS:
            return self._turned_rad >= 2.0 * math.pi * item.param1
        return False  # NAV_LOITER_UNLIM and RTL loiter for ever
