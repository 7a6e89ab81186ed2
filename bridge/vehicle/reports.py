"""What the vehicle says as the flight goes on: status texts, mission progress, home.

``Reports(broadcast, missions, stats)`` turns the autopilot's events (mode changes,
waypoints, failsafes) and the world's (touchdown, faults) into STATUSTEXT, in
ArduPlane's words and the wire numbering ground stations use, with
MISSION_ITEM_REACHED for a waypoint reached or passed; and sends MISSION_CURRENT
when the current item changes and HOME_POSITION when home moves. These are events:
sent to every peer at once, never paced (bridge.vehicle.streams).
"""

import math
from collections.abc import Callable
from typing import Any, Protocol

from bridge.mavlink.dialect import mavlink
from bridge.vehicle import telemetry
from bridge.vehicle.mission_protocol import MissionProtocol
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.modes import Mode
from sitl.autopilot.status import AutopilotEvent
from sitl.cursor import EventCursor
from sitl.geodesy import LocalFrame
from sitl.sim.world import Event as WorldEvent

M = mavlink
SEVERITY = {
    "warning": M.MAV_SEVERITY_WARNING,
    "failsafe": M.MAV_SEVERITY_CRITICAL,
    "crash": M.MAV_SEVERITY_EMERGENCY,
    "fence": M.MAV_SEVERITY_CRITICAL,
}
MISSION_EVENT_KINDS = ("reached", "passed")
TEXT_ID_MODULO = 65536  # STATUSTEXT.id is a uint16; 0 means "a text in one chunk"


class TextCounter(Protocol):
    """The counter of STATUSTEXT messages sent (bridge.vehicle.vehicle.VehicleStats)."""

    statustexts: int


class Reports:
    """The events, mission progress and home of the module docstring, to every peer."""

    def __init__(
        self,
        broadcast: Callable[[Any], None],
        missions: MissionProtocol,
        stats: TextCounter,
    ) -> None:
        """``broadcast(message)`` sends to every peer; nothing reported yet."""
        self.broadcast = broadcast
        self.missions = missions
        self.stats = stats
        self._events: EventCursor[AutopilotEvent] = EventCursor()
        self._world_events: EventCursor[WorldEvent] = EventCursor()
        self._seq_reported: int | None = None
        self._home_reported: LocalFrame | None = None
        self._text_id = 0

    def start(self, loop: FlightLoop) -> None:
        """Report only what happens from now on."""
        self._events.skip(loop.autopilot.events)
        self._world_events.skip(loop.world.events)

    def mission_current_changed(self) -> None:
        """MISSION_CURRENT at the next ``progress`` (the current item may have changed)."""
        self._seq_reported = -1

    def text(self, severity: int, text: str) -> None:
        """STATUSTEXT to every peer (chunked when long), with a fresh id."""
        self._text_id = (self._text_id + 1) % TEXT_ID_MODULO or 1
        for message in telemetry.statustext(severity, text, self._text_id):
            self.stats.statustexts += 1
            self.broadcast(message)

    def events(self, loop: FlightLoop) -> None:
        """The autopilot's and the world's new events as STATUSTEXT (module docstring)."""
        for event in self._events.new(loop.autopilot.events):
            severity = SEVERITY.get(event.kind, M.MAV_SEVERITY_INFO)
            if event.seq is not None and event.kind in MISSION_EVENT_KINDS:
                # ArduPlane's words, in the wire numbering the ground stations use
                seq = self.missions.wire_seq(event.seq)
                distance = event.numbers.get("distance_m", math.nan)
                dist = f" dist {distance:.0f}m" if math.isfinite(distance) else ""
                self.text(severity, f"{event.kind.capitalize()} waypoint #{seq}{dist}")
                self.broadcast(M.MAVLink_mission_item_reached_message(seq))
            elif event.seq is not None and event.kind == "started":
                self.text(severity, f"Mission: item #{self.missions.wire_seq(event.seq)} started")
            else:
                self.text(severity, event.message)
        for world_event in self._world_events.new(loop.world.events):
            severity = SEVERITY.get(world_event.kind, M.MAV_SEVERITY_NOTICE)
            self.text(severity, world_event.message)

    def progress(self, loop: FlightLoop) -> None:
        """MISSION_CURRENT if the current item changed, HOME_POSITION if home moved."""
        seq = loop.autopilot.current_seq
        if seq != self._seq_reported:
            self._seq_reported = seq
            self.broadcast(self.mission_current(loop))
        home = loop.autopilot.home
        if home is not None and home != self._home_reported:
            self._home_reported = home
            self.broadcast(telemetry.home_position(home, loop))

    def mission_current(self, loop: FlightLoop) -> Any:
        """MISSION_CURRENT now: the current item on the wire, the total, MISSION_STATE."""
        ap = loop.autopilot
        total = self.missions.total
        current = ap.current_seq
        if total == 0:
            state = M.MISSION_STATE_NO_MISSION
        elif ap.mission_complete:
            state = M.MISSION_STATE_COMPLETE
        elif current is None:
            state = M.MISSION_STATE_NOT_STARTED
        elif ap.mode is Mode.AUTO and ap.armed:
            state = M.MISSION_STATE_ACTIVE
        else:
            state = M.MISSION_STATE_PAUSED
        if current is None:
            current = max(0, total - 1) if ap.mission_complete else 0
        seq = self.missions.wire_seq(current) if total else 0
        return telemetry.mission_current(seq, total, state, ap.mode is Mode.AUTO)
