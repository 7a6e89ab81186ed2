"""What ``sitl fly`` shows while it flies and when it ends (rich).

``FlightProgress`` is the live line: mode, mission item, distance to go, altitude,
airspeed, simulated time and speed-up. On a terminal (or with ``--progress``) it
is a rich live line redrawn a few times a second with the events printed above
it; otherwise a plain line every ``PLAIN_EVERY_S`` of simulated time and one line
per event, so that logs and pipes stay readable. ``summary_table`` is the table
printed at the end (``FlightReport`` of bridge.run.summary).
"""

import math
import time
from types import TracebackType

from rich.console import Console
from rich.live import Live
from rich.table import Table
from rich.text import Text

from bridge.run.summary import POSITIONED_NAV_COMMANDS, FlightReport
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import NavKind
from sitl.autopilot.status import AutopilotEvent
from sitl.cursor import EventCursor
from sitl.sim.world import Event as WorldEvent

# Redraw the live line at most this often [Hz] (rich's own default is 4).
LIVE_REFRESH_HZ = 4.0
# Without a terminal: one plain progress line per this much simulated time [s].
PLAIN_EVERY_S = 30.0
M_PER_KM = 1000.0
# The summary table lists at most this many events (the JSON has them all).
MAX_TABLE_EVENTS = 24


def distance_to_go_m(loop: FlightLoop) -> float:
    """Ground distance [m] left: to the current target, then along the items after it.

    On a loiter circle (RTL, LOITER): the distance to the circle. NaN before the
    autopilot has a target.
    """
    status = loop.autopilot.status
    items = loop.autopilot.mission_items
    if status is None or status.target is None:
        return math.nan
    target = status.target
    truth = loop.truth
    frame = loop.autopilot.home or loop.home
    here = frame.to_ne(truth.lat_deg, truth.lon_deg)
    point = target.target_ne_m
    if target.kind is NavKind.COURSE and target.seq is not None:  # a take-off: its point
        item = items[target.seq]
        if item.lat_deg or item.lon_deg:
            point = frame.to_ne(item.lat_deg, item.lon_deg)
    to_target = math.dist(here, point)
    if target.kind is NavKind.LOITER:
        to_target = abs(to_target - target.radius_m)
    if target.seq is None:
        return to_target
    rest = 0.0
    for item in items[target.seq + 1 :]:
        if item.command in POSITIONED_NAV_COMMANDS and (item.lat_deg or item.lon_deg):
            nxt = frame.to_ne(item.lat_deg, item.lon_deg)
            rest += math.dist(point, nxt)
            point = nxt
    return to_target + rest


def progress_text(loop: FlightLoop, speedup: float) -> str:
    """One progress line (no markup): the autopilot's mission as it is now."""
    pilot = loop.autopilot
    items = pilot.mission_items
    status = pilot.status
    truth = loop.truth
    alt_rel = truth.alt_msl_m - loop.home.alt_msl_m
    parts = [f"t {truth.time_s:7.1f} s"]
    if status is None or not loop.active:
        parts.append("settling")
    else:
        parts.append(status.mode.name + ("" if pilot.armed else " (disarmed)"))
        seq = None if status.target is None else status.target.seq
        if items:
            parts.append(f"item {'-' if seq is None else seq}/{len(items) - 1}")
        to_go = distance_to_go_m(loop)
        if math.isfinite(to_go):
            parts.append(f"{to_go / M_PER_KM:6.2f} km to go")
    parts.append(f"alt {alt_rel:6.0f} m")
    parts.append(f"{truth.true_airspeed_mps:5.1f} m/s")
    if math.isfinite(speedup):
        parts.append(f"{speedup:5.0f}x")
    return " | ".join(parts)


class FlightProgress:
    """The live progress line and the event lines; a context manager around the flight."""

    def __init__(self, console: Console, live: bool | None = None) -> None:
        """``live`` None: a rich live line when ``console`` is a terminal, else plain lines."""
        self.console = console
        self.live = console.is_terminal if live is None else live
        self._live: Live | None = None
        self._wall0 = time.perf_counter()
        self._sim0 = 0.0
        self._last_draw = -math.inf
        self._next_plain_s = PLAIN_EVERY_S
        self._events: EventCursor[AutopilotEvent] = EventCursor()
        self._world_events: EventCursor[WorldEvent] = EventCursor()

    def __enter__(self) -> "FlightProgress":
        """Start the live line (if live) and the speed-up clock."""
        self._wall0 = time.perf_counter()
        if self.live:
            self._live = Live(
                Text("starting"),
                console=self.console,
                refresh_per_second=LIVE_REFRESH_HZ,
                transient=True,
            )
            self._live.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        """Stop the live line."""
        if self._live is not None:
            self._live.stop()
            self._live = None

    def speedup(self, loop: FlightLoop) -> float:
        """Simulated over wall time since the start (NaN at first)."""
        wall = time.perf_counter() - self._wall0
        return (loop.time_s - self._sim0) / wall if wall > 0.0 else math.nan

    def update(self, loop: FlightLoop) -> None:
        """Print new events; redraw the line when due (call often, it is cheap)."""
        self._print_events(loop)
        if self._live is not None:
            now = time.perf_counter()
            if now - self._last_draw >= 1.0 / LIVE_REFRESH_HZ:
                self._last_draw = now
                self._live.update(Text(progress_text(loop, self.speedup(loop))))
        elif loop.time_s >= self._next_plain_s:
            self._next_plain_s += PLAIN_EVERY_S
            line = progress_text(loop, self.speedup(loop))
            self.console.print(line, markup=False, soft_wrap=True)

    def _say(self, line: str) -> None:
        self.console.print(line, markup=False, highlight=False, soft_wrap=True)

    def _print_events(self, loop: FlightLoop) -> None:
        for event in self._events.new(loop.autopilot.events):
            self._say(f"t {event.time_s:7.1f} s: {event.message}")
        for world_event in self._world_events.new(loop.world.events):
            self._say(f"t {world_event.time_s:7.1f} s: {world_event.message}")


def _number(value: float | None, unit: str, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f} {unit}"


def summary_table(report: FlightReport) -> Table:
    """The end-of-flight table: outcome, items, time, distance, errors, events."""
    table = Table(
        title=f"sitl fly: {report.outcome} (exit {report.exit_status})", show_header=False
    )
    table.add_column("figure", style="bold")
    table.add_column("value")
    if report.mission is not None:
        table.add_row("mission", report.mission)
    table.add_row("outcome", f"{report.outcome}: {report.reason}")
    reached = ", ".join(str(i) for i in report.items_reached) or "none"
    table.add_row(
        "items reached", f"{len(report.items_reached)} of {report.items_total}: {reached}"
    )
    if report.items_missing:
        table.add_row("items not reached", ", ".join(str(i) for i in report.items_missing))
    speedup = "-" if report.speedup is None else f"{report.speedup:.0f}x real time"
    table.add_row(
        "time",
        f"{report.sim_time_s:.1f} s simulated, {report.wall_time_s:.1f} s wall ({speedup}), "
        f"{report.cpu_time_s:.1f} s CPU",
    )
    table.add_row("distance flown", _number(report.distance_flown_m / M_PER_KM, "km", 2))
    table.add_row(
        "cross-track max / RMS",
        f"{_number(report.cross_track_max_m, 'm')} / {_number(report.cross_track_rms_m, 'm')}",
    )
    table.add_row(
        "altitude error max / RMS",
        f"{_number(report.alt_error_max_m, 'm')} / {_number(report.alt_error_rms_m, 'm')}",
    )
    table.add_row(
        "airspeed error max / RMS",
        f"{_number(report.airspeed_error_max_mps, 'm/s')} / "
        f"{_number(report.airspeed_error_rms_mps, 'm/s')}",
    )
    notable = [e for e in report.events if e.kind not in ("started",)]
    if report.touchdown_sink_mps is not None:
        within = report.stopped_within_m
        table.add_row(
            "landing",
            f"touchdown at {report.touchdown_sink_mps:.2f} m/s sink,"
            f" {report.touchdown_offset_m or 0.0:.0f} m from the NAV_LAND point"
            + ("" if within is None else f"; stopped {within:.0f} m from it"),
        )
    table.add_row("events", f"{len(report.events)} ({len(notable)} besides items started)")
    for event in notable[:MAX_TABLE_EVENTS]:
        table.add_row("", Text(f"{event.time_s:7.1f} s  {event.message}"))
    if len(notable) > MAX_TABLE_EVENTS:
        table.add_row("", f"... {len(notable) - MAX_TABLE_EVENTS} more (in --summary's JSON)")
    return table
