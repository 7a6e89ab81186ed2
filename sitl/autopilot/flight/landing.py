"""The landing's figures: where and how hard the wheels touched, and where the aircraft stopped.

``LandingWatch.check(loop)`` is fed after every update of a ``FlightLoop`` (the runner
does it). Once the autopilot reports ``landing: approach`` for a NAV_LAND item, the
watch takes the approach line from the mission item before it (the final approach fix)
to the NAV_LAND point (the touchdown point: missions/README.md) and measures:

- ``touchdown_sink_mps``: the descent rate [m/s, + down] of the wheel that touched
  first after the approach began (the world's touchdown event,
  sitl.model.contact.ContactEvent);
- ``touchdown_along_m`` / ``touchdown_cross_m``: the CG's position at that touchdown
  along the approach line past the NAV_LAND point [m] (+ beyond it) and across it [m]
  (+ right of the approach course); the position is the truth at the end of the
  update in which the event fell, moved back by its ground velocity to the event's time;
- ``touchdown_offset_m``: the horizontal distance [m] of that point from the NAV_LAND point;
- ``stopped_within_m``: the horizontal distance [m] from the NAV_LAND point to where the
  aircraft was when the autopilot reported ``landing: stopped``.

A figure is None (JSON null) when the flight never got there. Pure: reads the loop.
"""

import math
from dataclasses import dataclass

from sitl.autopilot.control.takeoff import RunwayLine
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import NAV_COMMANDS, Command
from sitl.autopilot.status import AutopilotEvent
from sitl.cursor import EventCursor
from sitl.sim.world import Event

APPROACH_MESSAGE = "landing: approach"  # sitl.autopilot.runway
STOPPED_MESSAGE = "landing: stopped"


@dataclass(frozen=True)
class LandingFigures:
    """The landing's figures (module docstring); SI, None where not measured."""

    touchdown_sink_mps: float | None = None
    touchdown_along_m: float | None = None
    touchdown_cross_m: float | None = None
    touchdown_offset_m: float | None = None
    stopped_within_m: float | None = None


class LandingWatch:
    """Measures the landing of a flight (module docstring); ``check`` it after every update."""

    def __init__(self) -> None:
        """Before the approach: nothing measured."""
        self._autopilot = EventCursor[AutopilotEvent]()
        self._world = EventCursor[Event]()
        self._line: RunwayLine | None = None
        self._land_ne: tuple[float, float] | None = None
        self._approach_s = math.inf
        self.figures = LandingFigures()

    def check(self, loop: FlightLoop) -> None:
        """Take the events since the last check and measure what they mark."""
        for event in self._autopilot.new(loop.autopilot.events):
            if event.kind != "landing":
                continue
            message = event.message
            if message == APPROACH_MESSAGE and self._line is None:
                self._start(loop, event.seq, event.time_s)
            elif message == STOPPED_MESSAGE and self._land_ne is not None:
                north, east = self._position_ne(loop, loop.time_s)
                within = math.hypot(north - self._land_ne[0], east - self._land_ne[1])
                self.figures = _with(self.figures, stopped_within_m=within)
        for contact in self._world.new(loop.world.events):
            if (
                contact.kind == "touchdown"
                and self._line is not None
                and contact.time_s >= self._approach_s
                and self.figures.touchdown_sink_mps is None
            ):
                self._touchdown(loop, contact)

    def _start(self, loop: FlightLoop, seq: int | None, time_s: float) -> None:
        items = loop.autopilot.mission_items
        if seq is None or not 0 <= seq < len(items) or items[seq].command != Command.NAV_LAND:
            return
        land = items[seq]
        land_ne = loop.home.to_ne(land.lat_deg, land.lon_deg)
        before = [
            item
            for item in items[:seq]
            if item.command in NAV_COMMANDS and item.command != Command.NAV_RETURN_TO_LAUNCH
        ]
        if before:
            start_ne = loop.home.to_ne(before[-1].lat_deg, before[-1].lon_deg)
        else:
            start_ne = self._position_ne(loop, loop.time_s)
        heading = math.atan2(land_ne[1] - start_ne[1], land_ne[0] - start_ne[0])
        self._line = RunwayLine(land_ne, heading)
        self._land_ne = land_ne
        self._approach_s = time_s

    def _touchdown(self, loop: FlightLoop, event: Event) -> None:
        assert self._line is not None and self._land_ne is not None
        ne = self._position_ne(loop, event.time_s)
        self.figures = _with(
            self.figures,
            touchdown_sink_mps=float(event.numbers.get("sink_rate_mps", math.nan)),
            touchdown_along_m=self._line.along_m(ne),
            touchdown_cross_m=self._line.cross_track_m(ne),
            touchdown_offset_m=math.hypot(ne[0] - self._land_ne[0], ne[1] - self._land_ne[1]),
        )

    @staticmethod
    def _position_ne(loop: FlightLoop, time_s: float) -> tuple[float, float]:
        """The CG north/east of home [m] at ``time_s`` (at most an update before now)."""
        truth = loop.truth
        north, east = loop.home.to_ne(truth.lat_deg, truth.lon_deg)
        back_s = truth.time_s - time_s
        vn, ve, _ = truth.velocity_ned_mps
        return north - vn * back_s, east - ve * back_s


def _with(figures: LandingFigures, **changes: float) -> LandingFigures:
    """``figures`` with some of its fields measured (finite values only; else None)."""
    values = {**figures.__dict__}
    for name, value in changes.items():
        values[name] = value if math.isfinite(value) else None
    return LandingFigures(**values)
