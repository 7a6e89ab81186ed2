"""A flight on an autopilot the simulator started: tracking, progress, summary, exit status.

The generic half of ``sitl fly --ardupilot BIN`` and ``--px4 BUILD_DIR``
(bridge.ardupilot.launch, bridge.px4.launch): a ``LaunchedFlight`` is the link
runner's hooks (bridge.run.hooks). Once the link listens it starts the autopilot
(the launcher's ``start``: a bridge.run.child.ChildProcess and, with a mission, a
MAVLink driver thread: bridge.ardupilot.mission_link, bridge.px4.mission_link);
after each step it tracks the flight (closest approach to every waypoint, the
distance flown), prints the progress line every PLAIN_EVERY_S of simulated time
and the autopilot's STATUSTEXT as they come; it ends the run when the driver is
done (every expected item reached) or failed, or the autopilot exited. ``finish``
turns it into the built-in main job's FlightReport (bridge.run.summary): the same
table, ``--summary`` JSON and exit statuses. An item counts as reached when the
autopilot said so (MISSION_ITEM_REACHED) and, for a waypoint, our truth came
within REACH_TOLERANCE_M of it.
"""

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
from rich.console import Console

from bridge.run.builtin import DEFAULT_MISSION_DURATION_S, mission_heading_deg
from bridge.run.child import ChildProcess
from bridge.run.hooks import RunHooks
from bridge.run.progress import PLAIN_EVERY_S, summary_table
from bridge.run.stop import EXIT_INTERRUPTED, StopFlag
from bridge.run.summary import (
    EXIT_STATUS,
    EventLine,
    FlightReport,
    Outcome,
    decide_outcome,
    expected_items,
)
from sitl.autopilot.control.guidance import leg_cross_track_m
from sitl.autopilot.flight.summary import CAPTURE_CROSS_TRACK_M, CAPTURE_NU_RAD, SquareSums
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import load_mission
from sitl.frames import wrap_pi
from sitl.geodesy import LocalFrame
from sitl.sim.world import World

EXIT_DEPARTED = 1  # the runners' crash status (bridge.px4.run)
# Our own check of a waypoint: the closest approach [m] of the aircraft to it. The
# autopilots reach a waypoint within their radius (100 m in missions/ardupilot/c172.parm,
# 120 m in missions/px4/c172.params) or when they pass the line through it.
REACH_TOLERANCE_M = 200.0
TRACK_EVERY_STEPS = 25  # closest approaches and distance at 10 Hz of simulated time


class Driver(Protocol):
    """The MAVLink driver thread (bridge.ardupilot.mission_link.MissionDriver)."""

    state: Any
    finished: Any
    error: str | None

    def start(self) -> None: ...
    def mode_name(self) -> str: ...
    def stop(self) -> None: ...
    def join(self, timeout: float | None = None) -> None: ...


@dataclass(frozen=True)
class Launched:
    """What the flight is: the autopilot's name, the mission, where and how it starts."""

    name: str  # "ArduPlane", "PX4"
    home: LocalFrame
    items: tuple[MissionItem, ...] = ()
    mission: Path | None = None
    aircraft: str = "c172"
    seed: int = 0
    air_start: bool = False
    summary: Path | None = None
    settings: dict[str, Any] = field(default_factory=dict)


Start = Callable[[Any], tuple[ChildProcess, "Driver | None"]]


class LaunchedFlight(RunHooks):
    """The runner's hooks: start the autopilot once bound, track the flight after each step."""

    def __init__(self, launched: Launched, start: Start, console: Console) -> None:
        """``start(link)``: the launcher's, gives the child and the driver (None: no mission)."""
        self.launched = launched
        self._start = start
        self.console = console
        self.child: ChildProcess | None = None
        self.driver: Driver | None = None
        self.home = launched.home
        items = launched.items
        self.expected = expected_items(items)
        self.targets = {
            i: self.home.to_ne(items[i].lat_deg, items[i].lon_deg)
            for i in self.expected
            if items[i].command != Command.NAV_TAKEOFF
        }
        self.closest_m = dict.fromkeys(self.targets, math.inf)
        # the straight legs, by the index of their end: from the item before with a position;
        # not the one from a take-off (each autopilot starts it where its climb ended)
        self.legs = {
            i: (self.home.to_ne(items[j].lat_deg, items[j].lon_deg), self.targets[i])
            for j, i in itertools.pairwise(self.expected)
            if i in self.targets and items[j].command != Command.NAV_TAKEOFF
        }
        self.captured: set[int] = set()  # the legs (by end index) captured so far
        self.cross_track = SquareSums()  # the truth's, on every leg after its capture
        self.distance_m = 0.0
        self._last_ne: tuple[float, float] | None = None
        self.steps = 0
        self._next_line_s = 0.0
        self._texts_seen = 0
        self._reached_seen = 0
        self.events: list[EventLine] = []
        self.world: World | None = None
        self.started_wall = time.monotonic()

    # -- RunHooks ---------------------------------------------------------------------
    def bound(self, link: Any) -> None:
        """Start the autopilot pointed at ``link`` (and the mission thread)."""
        self.child, self.driver = self._start(link)
        name = self.launched.name
        self.console.print(
            f"sitl: started {name} (pid {self.child.proc.pid}), log {self.child.log_path}"
        )
        if self.driver is not None:
            self.driver.start()

    def after_step(self, world: World) -> bool:
        """Track the flight; False once the mission ended or the autopilot is gone."""
        self.world = world
        self.steps += 1
        if self.steps % TRACK_EVERY_STEPS == 0:
            self._track(world)
        return self._going()

    def idle(self) -> bool:
        """No autopilot talking for a while: go on only while it lives."""
        return self._going()

    # -- the flight ------------------------------------------------------------------
    def _track(self, world: World) -> None:
        truth = world.simulation.truth()
        here = self.home.to_ne(truth.lat_deg, truth.lon_deg)
        if self._last_ne is not None:
            self.distance_m += math.dist(here, self._last_ne)
        self._last_ne = here
        for i, point in self.targets.items():
            self.closest_m[i] = min(self.closest_m[i], math.dist(here, point))
        if self.driver is not None:
            self._track_leg(here, truth.velocity_ned_mps, self.driver)
            self._tell(world, self.driver)
        if truth.time_s >= self._next_line_s:
            self._next_line_s = truth.time_s + PLAIN_EVERY_S
            self.console.print(self._progress_line(world), highlight=False)

    def _track_leg(
        self, here: tuple[float, float], velocity_ned_mps: tuple[float, ...], driver: Driver
    ) -> None:
        """The truth's cross-track on the leg the autopilot flies, once captured.

        As the built-in autopilot's summary counts it (sitl.autopilot.flight.summary): a
        leg from its capture on, within CAPTURE_CROSS_TRACK_M of the line and heading
        along it within CAPTURE_NU_RAD (here the ground track's angle to the leg).
        """
        seq = driver.state.current_seq
        if seq is None or not driver.state.reached:  # (the take-off is no leg)
            return
        index = seq - driver.seq_offset  # type: ignore[attr-defined]
        leg = self.legs.get(index)
        if leg is None or index in driver.state.reached:  # (past its end: a loiter, a turn)
            return
        (sn, se), (tn, te) = leg
        xtrack = leg_cross_track_m(leg[0], leg[1], *here)
        if index not in self.captured:
            vn, ve = velocity_ned_mps[0], velocity_ned_mps[1]
            angle = wrap_pi(math.atan2(ve, vn) - math.atan2(te - se, tn - sn))
            if abs(xtrack) >= CAPTURE_CROSS_TRACK_M or abs(angle) >= CAPTURE_NU_RAD:
                return
            self.captured.add(index)
        self.cross_track.add(np.array([xtrack]))

    def _tell(self, world: World, driver: Driver) -> None:
        state = driver.state
        now = world.time_s
        name = self.launched.name
        for text in state.texts[self._texts_seen :]:
            self.events.append(EventLine(now, "autopilot", "text", f"{name}: {text}"))
            self.console.print(f"sitl: t = {now:7.1f} s  {name}: {text}", highlight=False)
        self._texts_seen = len(state.texts)
        for index in state.reached[self._reached_seen :]:
            line = EventLine(now, "autopilot", "reached", f"item {index} reached", index)
            self.events.append(line)
        self._reached_seen = len(state.reached)

    def _progress_line(self, world: World) -> str:
        """The built-in job's progress fields (bridge.run.progress.progress_text)."""
        truth = world.simulation.truth()
        parts = [f"t {truth.time_s:7.1f} s"]
        driver = self.driver
        if driver is not None:
            state = driver.state
            parts.append(state.phase if state.phase != "flying" else driver.mode_name())
            seq = state.current_seq
            item = "-" if seq is None else str(seq - driver.seq_offset)  # type: ignore[attr-defined]
            parts.append(f"item {item}/{len(self.launched.items) - 1}")
        parts.append(f"alt {truth.alt_msl_m - self.home.alt_msl_m:6.0f} m")
        parts.append(f"{truth.true_airspeed_mps:5.1f} m/s")
        wall = time.monotonic() - self.started_wall
        if wall > 0:
            parts.append(f"{truth.time_s / wall:5.0f}x")
        return " | ".join(parts)

    def _going(self) -> bool:
        if self.child is not None and not self.child.alive:
            name = self.launched.name
            self.console.print(f"sitl: {name} exited ({self.child.proc.returncode})")
            return False
        driver = self.driver
        return driver is None or not driver.finished.is_set()

    def stop(self) -> None:
        """Stop the mission thread and the autopilot's whole process group."""
        if self.driver is not None:
            self.driver.stop()
            self.driver.join(5.0)
        if self.child is not None:
            self.child.stop()
            for line in self.child.tail():
                self.console.print(
                    f"sitl: {self.child.log_path.name}: {line}", highlight=False, markup=False
                )


def run_launched(
    launched: Launched,
    start: Start,
    fly: Callable[[StopFlag, RunHooks], int],
    console: Console | None = None,
) -> int:
    """Fly with the autopilot ``start`` starts (module docstring); the exit status.

    ``fly(stop, hooks)`` runs the link runner (it owns the signals: ``stop`` is set by
    one); however it ends, the driver and the autopilot's process group are stopped,
    then the summary printed.
    """
    console = console or Console(highlight=False)
    flight = LaunchedFlight(launched, start, console)
    stop = StopFlag()
    cpu0 = time.process_time()
    try:
        status = fly(stop, flight)
    finally:
        flight.stop()  # (every way out: the autopilot's group is stopped)
    if not launched.items:
        return status
    interrupted = bool(stop) or status == EXIT_INTERRUPTED
    report = _report(launched, flight, status, interrupted, time.process_time() - cpu0)
    console.print(summary_table(report))
    if launched.summary is not None:
        report.write(launched.summary)
    return report.exit_status


def _report(
    launched: Launched, hooks: LaunchedFlight, status: int, interrupted: bool, cpu_s: float
) -> FlightReport:
    """The built-in main job's FlightReport of a launched autopilot's flight."""
    driver = hooks.driver
    if hooks.world is not None:  # touchdowns, liftoffs, a crash: the world's own events
        hooks.events.extend(
            EventLine(e.time_s, "world", e.kind, e.message) for e in hooks.world.events
        )
        hooks.events.sort(key=lambda e: e.time_s)
    reached_ap = [] if driver is None else driver.state.reached
    ours = {i for i, d in hooks.closest_m.items() if d <= REACH_TOLERANCE_M}
    reached = tuple(i for i in reached_ap if i in ours or i not in hooks.targets)
    missing = tuple(i for i in hooks.expected if i not in reached)
    done = driver is not None and driver.state.phase == "done"
    texts = [] if driver is None else driver.state.texts
    failsafe = any("failsafe" in t.lower() for t in texts)
    outcome, reason = decide_outcome(
        has_mission=True,
        crashed=status == EXIT_DEPARTED,
        interrupted=interrupted,
        end_state="last item reached" if done else None,
        failsafe=failsafe,
        all_reached=not missing,
    )
    if driver is not None and driver.error is not None and outcome is not Outcome.CRASHED:
        outcome, reason = Outcome.INCOMPLETE, f"{launched.name}: {driver.error}"
    far = [f"{i} ({hooks.closest_m[i]:.0f} m)" for i in reached_ap if i not in reached]
    if far:
        reason += (
            f"; reached per {launched.name} but not within {REACH_TOLERANCE_M:.0f} m: "
            + ", ".join(far)
        )
    world = hooks.world
    sim_s = 0.0 if world is None else world.time_s
    wall_s = time.monotonic() - hooks.started_wall
    state = None if driver is None else driver.state
    return FlightReport(
        outcome=outcome.value,
        exit_status=EXIT_STATUS[outcome],
        reason=reason,
        mission=None if launched.mission is None else str(launched.mission),
        aircraft=launched.aircraft,
        seed=launched.seed,
        start="air" if launched.air_start else "runway",
        sim_time_s=sim_s,
        wall_time_s=wall_s,
        cpu_time_s=cpu_s,
        speedup=sim_s / wall_s if wall_s > 0 else None,
        steps=hooks.steps,
        items_total=len(hooks.expected),
        items_reached=reached,
        items_missing=missing,
        distance_flown_m=hooks.distance_m,
        cross_track_max_m=_finite(hooks.cross_track.max),
        cross_track_rms_m=_finite(hooks.cross_track.rms),
        alt_error_max_m=_max_abs(state.alt_errors_m if state else []),
        alt_error_rms_m=_rms(state.alt_errors_m if state else []),
        airspeed_error_max_mps=_max_abs(state.airspeed_errors_mps if state else []),
        airspeed_error_rms_mps=_rms(state.airspeed_errors_mps if state else []),
        alpha_max_deg=None,
        position_error_rms_m=None,
        end_state="last item reached" if done else None,
        error=None if driver is None else driver.error,
        events=tuple(hooks.events),
        settings={
            **launched.settings,
            "closest_approach_m": {str(i): _finite(d) for i, d in hooks.closest_m.items()},
            # the autopilot's own NAV_CONTROLLER_OUTPUT.xtrack_error (its legs, its estimate)
            "autopilot_cross_track_max_m": _max_abs(state.xtrack_errors_m if state else []),
            "legs_captured": sorted(hooks.captured),
        },
    )


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _max_abs(values: Sequence[float]) -> float | None:
    return max((abs(v) for v in values), default=None)


def _rms(values: Sequence[float]) -> float | None:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else None


RequestT = TypeVar("RequestT")


def with_mission(
    run: RequestT, mission: str | None
) -> tuple[RequestT, tuple[MissionItem, ...], Path | None]:
    """A launcher's run request started at ``mission``'s home, on its runway heading.

    ``run`` is a link runner's request (a frozen dataclass with ``lat_deg``, ``lon_deg``,
    ``field_elevation_m``, ``heading_deg`` and ``duration_s``): home from the mission
    file where it has one, the heading of its first leg (bridge.run.builtin), the
    built-in main job's duration when none is given. Returns the request, the mission's
    items and its path (``()`` and None without a mission). MissionFileError: a bad file.
    """
    if mission is None:
        return run, (), None
    path = Path(mission)
    loaded = load_mission(path)
    items = tuple(loaded.items)
    r: Any = run
    home = loaded.home or (r.lat_deg, r.lon_deg, r.field_elevation_m)
    heading = mission_heading_deg(items, LocalFrame(*home))
    started = replace(
        r,
        lat_deg=home[0],
        lon_deg=home[1],
        field_elevation_m=home[2],
        heading_deg=r.heading_deg if heading is None else heading,
        duration_s=r.duration_s or DEFAULT_MISSION_DURATION_S,
    )
    return started, items, path
