"""How a ``sitl fly`` run ended and what it measured: outcome, exit status, summary.

The runner feeds ``CompletionWatch.check(loop)`` while it flies; the watch says when
the mission is over (the end states below). At the end ``flight_report`` turns the
loop into a ``FlightReport``: the outcome, its exit status and the figures of
``sitl.autopilot.flight.loop.FlightSummary`` plus the distance flown and the events, in
SI units, written as JSON with ``--summary``.

A mission is over when the vehicle is in one of its end states:

| end state           | when                                                            |
|---------------------|-----------------------------------------------------------------|
| loitering over home | RTL mode (an RTL item or the mission's end), on its circle about  |
|                     | home (within LOITER_ON_CIRCLE_TOLERANCE_M) for LOITER_CONFIRM_S   |
| final loiter        | AUTO on the mission's last NAV item, a NAV_LOITER_UNLIM, on its    |
|                     | circle for LOITER_CONFIRM_S                                        |
| landed              | after the mission's NAV_LAND, on the ground below                 |
|                     | LANDED_GROUND_SPEED_MPS (or disarmed) for LANDED_CONFIRM_S         |

Exit status (``EXIT_STATUS``): 0 completed (every NAV item with a position reached,
then an end state) or served (no mission: stopped by Ctrl-C / SIGTERM or at
--duration); 1 crashed or departed (non-finite state); 2 bad input (the CLI's,
e.g. a malformed mission file, named); 3 timeout (--duration reached before an end
state); 4 failsafe (the autopilot reported a failsafe event); 5 incomplete (an end
state reached with items passed or skipped); 130 interrupted (Ctrl-C or SIGTERM
during a mission).
"""

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from sitl.autopilot.flight.landing import LandingFigures
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.flight.summary import FlightSummary
from sitl.autopilot.mission.executor import (
    LOITER_ON_CIRCLE_TOLERANCE_M,
    NAV_COMMANDS,
    Command,
    MissionItem,
    NavKind,
)
from sitl.autopilot.modes import Mode

# On the end circle this long [s] of simulated time counts as loitering there
# (about a third of a 500 m circle at 50 m/s).
LOITER_CONFIRM_S = 20.0
# Landed: on the ground slower than this [m/s] for this long [s].
LANDED_GROUND_SPEED_MPS = 1.0
LANDED_CONFIRM_S = 2.0
# Wheels on the ground: the aircraft's height above the field below this [m].
ON_GROUND_HEIGHT_M = 3.0
# The event kind the autopilot reports failsafes with (sitl.autopilot.autopilot).
FAILSAFE_EVENT = "failsafe"
# The event kinds that reach a mission item (sitl.autopilot.mission.executor): a waypoint,
# a loiter circle or a take-off altitude "reached", a NAV_LAND "landed".
REACHED_EVENTS = frozenset({"reached", "landed"})


class Outcome(Enum):
    """How a run ended (the value is the word in the summary and its JSON)."""

    COMPLETED = "completed"
    SERVED = "served"  # no mission: stopped by a signal or at --duration
    CRASHED = "crashed"
    TIMEOUT = "timeout"
    FAILSAFE = "failsafe"
    INCOMPLETE = "incomplete"
    INTERRUPTED = "interrupted"


EXIT_STATUS = {
    Outcome.COMPLETED: 0,
    Outcome.SERVED: 0,
    Outcome.CRASHED: 1,
    Outcome.TIMEOUT: 3,
    Outcome.FAILSAFE: 4,
    Outcome.INCOMPLETE: 5,
    Outcome.INTERRUPTED: 130,  # 128 + SIGINT, the shell's convention
}

# Commands that are flown to a position and end with a "reached" event.
POSITIONED_NAV_COMMANDS = frozenset(NAV_COMMANDS - {Command.NAV_RETURN_TO_LAUNCH})


def expected_items(items: Sequence[MissionItem]) -> tuple[int, ...]:
    """The mission items (indexes) a completed flight reaches: NAV items but RTL."""
    return tuple(i for i, item in enumerate(items) if item.command in POSITIONED_NAV_COMMANDS)


def _last_nav(items: Sequence[MissionItem]) -> int | None:
    navs = [i for i, item in enumerate(items) if item.command in NAV_COMMANDS]
    return navs[-1] if navs else None


class CompletionWatch:
    """Tells when a mission is over (an end state of the module table); ``check`` it often."""

    def __init__(self, items: Sequence[MissionItem]) -> None:
        """Watch a flight of ``items`` (the autopilot's mission at the start)."""
        self.items = tuple(items)
        last = _last_nav(self.items)
        self._final_loiter = (
            last
            if last is not None and self.items[last].command == Command.NAV_LOITER_UNLIM
            else None
        )
        self._lands = any(item.command == Command.NAV_LAND for item in self.items)
        self._since_s: float | None = None
        self.end_state: str | None = None  # once over: "loitering over home", ...

    def check(self, loop: FlightLoop) -> bool:
        """True once the flight is in an end state (``end_state`` says which)."""
        if self.end_state is not None:
            return True
        state = self._state_now(loop)
        now = loop.time_s
        if state is None:
            self._since_s = None
            return False
        if self._since_s is None:
            self._since_s = now
        confirm = LANDED_CONFIRM_S if state == "landed" else LOITER_CONFIRM_S
        if now - self._since_s >= confirm:
            self.end_state = state
            return True
        return False

    def _state_now(self, loop: FlightLoop) -> str | None:
        pilot = loop.autopilot
        status = pilot.status
        if status is None or not loop.active:
            return None
        truth = loop.truth
        if self._lands and _landed_state(loop, pilot.armed):
            return "landed"
        target = status.target
        if target is None or target.kind is not NavKind.LOITER:
            return None
        final = (
            status.mode is Mode.AUTO
            and self._final_loiter is not None
            and target.seq == self._final_loiter
        )
        if status.mode is not Mode.RTL and not final:
            return None
        north, east = loop.home.to_ne(truth.lat_deg, truth.lon_deg)
        cn, ce = target.target_ne_m
        off_circle = abs(math.hypot(north - cn, east - ce) - target.radius_m)
        if off_circle > LOITER_ON_CIRCLE_TOLERANCE_M:
            return None
        return "loitering over home" if status.mode is Mode.RTL else "final loiter"


def _landed_state(loop: FlightLoop, armed: bool) -> bool:
    """On the ground, slow (or disarmed), after a touchdown event."""
    truth = loop.truth
    if truth.ground_alt_msl_m is None:
        return False
    if truth.alt_msl_m - truth.ground_alt_msl_m > ON_GROUND_HEIGHT_M:
        return False
    if not any(e.kind == "touchdown" for e in loop.world.events):
        return False
    vn, ve, _ = truth.velocity_ned_mps
    return not armed or math.hypot(vn, ve) < LANDED_GROUND_SPEED_MPS


def _finite(value: float) -> float | None:
    """NaN / inf -> None (JSON null)."""
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class EventLine:
    """One event of the flight: simulated time [s], source, kind and message."""

    time_s: float
    source: str  # "autopilot" or "world"
    kind: str
    message: str
    seq: int | None = None  # the mission item (autopilot events that have one)


@dataclass(frozen=True)
class FlightReport:
    """The summary of a ``sitl fly`` run (SI units; None where nothing was measured)."""

    outcome: str
    exit_status: int
    reason: str
    mission: str | None
    aircraft: str
    seed: int
    start: str  # "air" or "runway"
    sim_time_s: float
    wall_time_s: float
    cpu_time_s: float  # this process's CPU time while flying (a busy machine's honest figure)
    speedup: float | None  # simulated over wall time
    steps: int
    items_total: int
    items_reached: tuple[int, ...]
    items_missing: tuple[int, ...]
    distance_flown_m: float
    cross_track_max_m: float | None
    cross_track_rms_m: float | None
    alt_error_max_m: float | None
    alt_error_rms_m: float | None
    airspeed_error_max_mps: float | None
    airspeed_error_rms_mps: float | None
    alpha_max_deg: float | None
    position_error_rms_m: float | None
    end_state: str | None
    error: str | None
    events: tuple[EventLine, ...] = field(default=())
    # the landing (sitl.autopilot.flight.landing; None without a NAV_LAND flown)
    touchdown_sink_mps: float | None = None
    touchdown_along_m: float | None = None
    touchdown_cross_m: float | None = None
    touchdown_offset_m: float | None = None
    stopped_within_m: float | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The report as JSON-ready data (events as objects)."""
        data = asdict(self)
        data["items_reached"] = list(self.items_reached)
        data["items_missing"] = list(self.items_missing)
        data["events"] = [asdict(e) for e in self.events]
        data["settings"] = dict(self.settings)
        return data

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write the JSON (``allow_nan`` off: every number finite or null)."""
        Path(path).write_text(json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n")


def decide_outcome(
    *,
    has_mission: bool,
    crashed: bool,
    interrupted: bool,
    end_state: str | None,
    failsafe: bool,
    all_reached: bool,
) -> tuple[Outcome, str]:
    """The outcome and a one-line reason, in order of precedence."""
    if crashed:
        return Outcome.CRASHED, "the flight ended in a crash or a departure"
    if not has_mission:
        return Outcome.SERVED, "stopped" if interrupted else "duration reached"
    if failsafe:
        return Outcome.FAILSAFE, "a failsafe took over the mission"
    if end_state is not None:
        if all_reached:
            return Outcome.COMPLETED, f"all items reached, {end_state}"
        return Outcome.INCOMPLETE, f"{end_state} with items not reached"
    if interrupted:
        return Outcome.INTERRUPTED, "stopped by a signal before the mission ended"
    return Outcome.TIMEOUT, "duration reached before the mission ended"


def flight_report(
    loop: FlightLoop,
    *,
    items: Sequence[MissionItem],
    has_mission: bool,
    interrupted: bool,
    end_state: str | None,
    wall_s: float,
    cpu_s: float,
    mission: str | None,
    start: str,
    seed: int,
    settings: Mapping[str, Any] | None = None,
    landing: LandingFigures | None = None,
) -> FlightReport:
    """The FlightReport of a finished loop (see the module docstring)."""
    summary: FlightSummary = loop.summary()
    events = [
        EventLine(e.time_s, "autopilot", e.kind, e.message, e.seq) for e in loop.autopilot.events
    ] + [EventLine(e.time_s, "world", e.kind, e.message) for e in loop.world.events]
    events.sort(key=lambda e: e.time_s)
    expected = expected_items(items)
    reached = tuple(  # in order, each once; a NAV_LAND is reached by landing
        dict.fromkeys(
            int(e.seq)
            for e in loop.autopilot.events
            if e.kind in REACHED_EVENTS and e.seq is not None
        )
    )
    missing = tuple(i for i in expected if i not in reached)
    failsafe = any(e.kind == FAILSAFE_EVENT for e in loop.autopilot.events)
    outcome, reason = decide_outcome(
        has_mission=has_mission,
        crashed=loop.error is not None,
        interrupted=interrupted,
        end_state=end_state,
        failsafe=failsafe,
        all_reached=not missing,
    )
    if loop.error is not None:
        reason = loop.error
    sim_s = loop.time_s
    return FlightReport(
        outcome=outcome.value,
        exit_status=EXIT_STATUS[outcome],
        reason=reason,
        mission=mission,
        aircraft=loop.world.config.aircraft.name,
        seed=seed,
        start=start,
        sim_time_s=sim_s,
        wall_time_s=wall_s,
        cpu_time_s=cpu_s,
        speedup=_finite(sim_s / wall_s) if wall_s > 0.0 else None,
        steps=loop.steps,
        items_total=len(expected),
        items_reached=reached,
        items_missing=missing,
        distance_flown_m=loop.history.distance_flown_m,
        cross_track_max_m=_finite(summary.cross_track_max_m),
        cross_track_rms_m=_finite(summary.cross_track_rms_m),
        alt_error_max_m=_finite(summary.alt_error_max_m),
        alt_error_rms_m=_finite(summary.alt_error_rms_m),
        airspeed_error_max_mps=_finite(summary.airspeed_error_max_mps),
        airspeed_error_rms_mps=_finite(summary.airspeed_error_rms_mps),
        alpha_max_deg=_finite(math.degrees(summary.alpha_max_rad)),
        position_error_rms_m=_finite(summary.position_error_rms_m),
        end_state=end_state,
        error=loop.error,
        events=tuple(events),
        settings=dict(settings or {}),
        **asdict(landing or LandingFigures()),
    )
