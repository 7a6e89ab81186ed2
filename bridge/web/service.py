"""What a run loop feeds the page with: ``WebFeed`` (any runner) and ``WebService`` (builtin).

``WebFeed`` is the component every runner calls after a physics step: ``due()`` (one
clock read: the page's rate is wall time, ``PAGE_RATE_HZ``) and, when due, ``world(...)``
with the world, the controls flown and what the autopilot says (mode, arming,
targets: the built-in autopilot's own, PX4's or ArduPilot's as their runners know it).
It also forwards the world's events (faults, touchdowns, a crash) and any the runner
adds (``event``). The PX4 runner (bridge/px4/run.py) calls it so; ``WebService`` is
the built-in runner's Service (bridge/run/service.py) around one, which also applies
the page's commands (``--web-controls``) to the FlightLoop at the next step, with
MQTT's grammar and rules (bridge.mqtt.commands).
"""

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from bridge.run.pacer import WallTicker
from bridge.web import frame as web_frame
from bridge.web import scene as web_scene
from bridge.web.server import WebServer
from sitl.autopilot.modes import Mode
from sitl.cursor import EventCursor
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.sim.faults import KNOWN, NEEDS_VALUE

if TYPE_CHECKING:
    from sitl.autopilot.flight.loop import FlightLoop
    from sitl.autopilot.mission.executor import MissionItem
    from sitl.profile.aircraft import AircraftProfile
    from sitl.sim.world import Event as WorldEvent
    from sitl.sim.world import World

# Frames per wall second pushed to the pages (the 10-30 Hz: a smooth needle).
PAGE_RATE_HZ = 20.0
# The mode buttons of the page (--web-controls) and the fault buttons: every fault
# that takes no value (sitl.sim.faults).
CONTROL_MODES = (Mode.AUTO, Mode.RTL, Mode.LOITER)
FAULT_BUTTONS = tuple(sorted(KNOWN - NEEDS_VALUE))


def hello(*, modes: Sequence[Mode] = CONTROL_MODES, playback: bool = False) -> dict[str, Any]:
    """The hello's keys: mode buttons, fault buttons, and whether this is a playback."""
    return {
        "modes": [m.name for m in modes],
        "faults": list(FAULT_BUTTONS),
        "playback": playback,
    }


def event_message(t_s: float, source: str, kind: str, message: str) -> dict[str, Any]:
    """One line of the page's event log."""
    return {"type": "event", "t_s": t_s, "source": source, "kind": kind, "message": message}


class WebFeed:
    """Feeds a WebServer from any runner (module docstring)."""

    def __init__(
        self,
        server: WebServer,
        home: LocalFrame,
        aircraft: "AircraftProfile",
        *,
        runway_heading_rad: float,
        loiter_radius_m: float,
        source: str,
        rate_hz: float = PAGE_RATE_HZ,
    ) -> None:
        """Feed ``server``: scene of ``home`` and ``aircraft`` (no mission yet)."""
        self.server = server
        self.home = home
        self.aircraft = aircraft
        self.runway_heading_rad = runway_heading_rad
        self.loiter_radius_m = loiter_radius_m
        self.source = source
        self.ticker = WallTicker(rate_hz)
        self._world_events: EventCursor[WorldEvent] = EventCursor()
        self.frames = 0
        self.mission(())

    def due(self) -> bool:
        """Time for a frame (wall clock)."""
        return self.ticker.due()

    def mission(self, items: "Sequence[MissionItem]") -> None:
        """Send the scene with ``items`` as the mission."""
        self.server.publish(
            web_scene.scene(
                self.home,
                self.runway_heading_rad,
                items,
                self.aircraft,
                self.loiter_radius_m,
                self.source,
            )
        )

    def world(
        self, world: "World", flown: Controls, autopilot: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        """Send the frame of ``world`` now, the controls flown and ``autopilot``'s keys."""
        frame = web_frame.truth_frame(world.simulation.truth(), self.home, flown)
        if autopilot:
            frame.update(autopilot)
        frame["type"] = "frame"
        self.server.publish(frame)
        self.frames += 1
        for e in self._world_events.new(world.events):
            self.event(e.time_s, "world", e.kind, e.message)
        return frame

    def event(self, t_s: float, source: str, kind: str, message: str) -> None:
        """Add a line to the page's event log."""
        self.server.publish(event_message(t_s, source, kind, message))


class WebService:
    """``--web`` for the built-in runner: a WebFeed of the FlightLoop, and its commands."""

    def __init__(self, server: WebServer, loop: "FlightLoop", aircraft: "AircraftProfile") -> None:
        """Serve ``loop`` on ``server`` (started)."""
        from sitl.autopilot.status import AutopilotEvent

        _, _, heading = loop.world.config.start.euler_rad
        self.server = server
        self.feed = WebFeed(
            server,
            loop.home,
            aircraft,
            runway_heading_rad=heading,
            loiter_radius_m=loop.params.loiter_radius_m,
            source="builtin",
        )
        self._items = loop.autopilot.mission_items
        self.feed.mission(self._items)
        self._events: EventCursor[AutopilotEvent] = EventCursor()

    def after_step(self, loop: "FlightLoop") -> None:
        """When due (wall clock): the frame, new events, a new mission, the page's commands."""
        if not self.feed.due():
            return
        autopilot = loop.autopilot
        if autopilot.mission_items is not self._items:
            self._items = autopilot.mission_items
            self.feed.mission(self._items)
        for command in self.server.commands():
            self._apply(loop, command)
        truth = loop.truth
        north, east = loop.home.to_ne(truth.lat_deg, truth.lon_deg)
        fields = web_frame.autopilot_fields(autopilot, north, east)
        self.feed.world(loop.world, loop.controls, fields)
        for e in self._events.new(autopilot.events):
            self.feed.event(e.time_s, "autopilot", e.kind, e.message)

    def _apply(self, loop: "FlightLoop", data: dict[str, Any]) -> None:
        """One page command (MQTT's grammar), applied now; answered on the page."""
        from bridge.mqtt.commands import CommandError, apply_command, parse_command

        t = loop.time_s
        try:
            command = parse_command(json.dumps(data))
        except CommandError as error:
            self._ack(data.get("command"), str(error), t)
            return
        error_text = apply_command(loop, command, t, reason="web page")
        self._ack(command.name, error_text, t)
        if error_text is None:
            self.feed.event(t, "web", "command", f"{command.name} from the page")

    def _ack(self, name: Any, error: str | None, t_s: float) -> None:
        self.server.publish(
            {"type": "ack", "ok": error is None, "command": name, "error": error, "t_s": t_s}
        )

    def close(self) -> None:
        """Stop the server."""
        self.server.close()
