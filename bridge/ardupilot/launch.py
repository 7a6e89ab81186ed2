"""``sitl fly --autopilot ardupilot --ardupilot BIN [--mission FILE]``: ArduPlane started by us.

One command flies a mission on a real ArduPlane SITL:

1. the JSON link is bound (bridge.ardupilot.run), then ArduPlane is started as a
   child in its own session and working folder (bridge.run.child), its output in
   ``arduplane.log`` next to the recording (or in a temporary folder): ``BIN --model
   JSON:127.0.0.1 --sim-port-out PORT --defaults missions/ardupilot/<profile>.parm
   -O lat,lon,alt,heading -I N --serial0 tcp:0 -w --speedup S`` (the profile's
   parameter file is its defaults: complete on its own; ``-w`` forgets whatever an
   earlier run stored; the home is ours, so that both agree on the origin);
2. with ``--mission``: the world starts at the mission's home heading for its first
   item (as the built-in main job does), and bridge.ardupilot.mission_link waits for
   ArduPilot's readiness, uploads the mission, sets AUTO and arms;
3. the lockstep runs until every NAV item with a position was reached (ArduPilot's
   MISSION_ITEM_REACHED, and our own closest approach within REACH_TOLERANCE_M of
   each waypoint), ``--duration``, a crash, a signal, or ArduPilot gone; the progress
   line and the summary table are the built-in main job's (bridge.run.progress,
   bridge.run.summary), and so are ``--summary`` and the exit statuses;
4. on every way out ArduPlane's whole process group is stopped.

Without ``--mission`` ArduPlane is simply served: ground stations connect to its
own MAVLink ports (TCP 5760 + 10 N, docs/PROTOCOL.md section 6) until a signal or
``--duration``.
"""

import argparse
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from rich.console import Console

from bridge.ardupilot.link import ArduPilotLink
from bridge.ardupilot.mission_link import MissionDriver
from bridge.ardupilot.run import ArduPilotRequest, OnBound, fly, request_from_args
from bridge.px4.run import EXIT_DEPARTED
from bridge.run.builtin import mission_heading_deg
from bridge.run.child import ChildProcess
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
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import load_mission
from sitl.geodesy import LocalFrame
from sitl.sim.world import World

PARAMS_DIR = Path(__file__).resolve().parents[2] / "missions" / "ardupilot"
MAVLINK_BASE_PORT = 5760  # ArduPilot SITL's SERIAL0 (TCP), + 10 per instance
INSTANCE_PORT_STEP = 10
DEFAULT_MISSION_DURATION_S = 3600.0  # the built-in main job's (bridge.run.builtin)
READY_TIMEOUT_S = 180.0  # wall time [s] for ArduPilot to boot, align and pass its checks
# Our own check of a waypoint: the closest approach [m] of the aircraft to it. ArduPlane
# reaches a waypoint within WP_RADIUS (100 m in missions/ardupilot/c172.parm) or when it
# passes the line through it; twice that is still "at the waypoint".
REACH_TOLERANCE_M = 200.0
TRACK_EVERY_STEPS = 25  # closest approaches and distance at 10 Hz of simulated time
NICE = 10  # the autopilot runs niced: the simulator answers first


@dataclass(frozen=True)
class LaunchRequest:
    """``sitl fly --autopilot ardupilot --ardupilot BIN``, validated."""

    run: ArduPilotRequest
    binary: Path
    params: Path
    instance: int = 0
    mission: Path | None = None
    items: tuple[MissionItem, ...] = ()
    summary: Path | None = None
    speedup: float = 1.0  # ArduPilot's --speedup (its pacing)
    workdir: Path | None = None  # None: a temporary folder

    @property
    def mavlink_url(self) -> str:
        """ArduPilot's SERIAL0, as pymavlink names it."""
        return f"tcp:127.0.0.1:{MAVLINK_BASE_PORT + INSTANCE_PORT_STEP * self.instance}"


class _Launch(OnBound):
    """The runner's hooks: start ArduPlane once bound, track the flight after each step."""

    def __init__(self, request: LaunchRequest, workdir: Path, console: Console) -> None:
        self.request = request
        self.workdir = workdir
        self.console = console
        self.child: ChildProcess | None = None
        self.driver: MissionDriver | None = None
        self.home = LocalFrame(
            request.run.lat_deg, request.run.lon_deg, request.run.field_elevation_m
        )
        self.expected = expected_items(request.items)
        self.targets = {
            i: self.home.to_ne(request.items[i].lat_deg, request.items[i].lon_deg)
            for i in self.expected
            if request.items[i].command != Command.NAV_TAKEOFF
        }
        self.closest_m = dict.fromkeys(self.targets, math.inf)
        self.distance_m = 0.0
        self._last_ne: tuple[float, float] | None = None
        self._steps = 0
        self._next_line_s = 0.0
        self._texts_seen = 0
        self._reached_seen = 0
        self.events: list[EventLine] = []
        self.world: World | None = None
        self.started_wall = time.monotonic()

    # -- OnBound ---------------------------------------------------------------------
    def bound(self, link: ArduPilotLink) -> None:
        """Start ArduPlane pointed at ``link`` (and the mission thread)."""
        r = self.request
        argv = [
            str(r.binary), "--model", "JSON:127.0.0.1", "--sim-port-out", str(link.port),
            "--defaults", str(r.params), "-O", r.run.home_argument(), "-I", str(r.instance),
            "--serial0", "tcp:0", "-w", "--speedup", f"{r.speedup:g}",
        ]  # fmt: skip
        log = self.workdir / "arduplane.log"
        self.child = ChildProcess(argv, self.workdir, log, nice=NICE)
        self.console.print(f"sitl: started ArduPlane (pid {self.child.proc.pid}), log {log}")
        if r.items:
            self.driver = MissionDriver(
                r.mavlink_url, r.items, self.home, self.expected, READY_TIMEOUT_S
            )
            self.driver.start()
        else:
            self.console.print(f"sitl: ArduPlane's MAVLink: {r.mavlink_url} (ground stations)")

    def after_step(self, world: World) -> bool:
        """Track the flight; False once the mission ended or ArduPlane is gone."""
        self.world = world
        self._steps += 1
        if self._steps % TRACK_EVERY_STEPS == 0:
            self._track(world)
        return self._going()

    def idle(self) -> bool:
        """No packets for a while: go on only while ArduPlane lives."""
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
        driver = self.driver
        if driver is not None:
            self._tell(world, driver)
        if truth.time_s >= self._next_line_s:
            self._next_line_s = truth.time_s + PLAIN_EVERY_S
            self.console.print(self._progress_line(world), highlight=False)

    def _tell(self, world: World, driver: MissionDriver) -> None:
        state = driver.state
        now = world.time_s
        for text in state.texts[self._texts_seen :]:
            self.events.append(EventLine(now, "autopilot", "text", f"ArduPilot: {text}"))
            self.console.print(f"sitl: t = {now:7.1f} s  ArduPilot: {text}", highlight=False)
        self._texts_seen = len(state.texts)
        for index in state.reached[self._reached_seen :]:
            self.events.append(
                EventLine(now, "autopilot", "reached", f"item {index} reached", index)
            )
        self._reached_seen = len(state.reached)

    def _progress_line(self, world: World) -> str:
        """The built-in job's progress fields (bridge.run.progress.progress_text)."""
        truth = world.simulation.truth()
        parts = [f"t {truth.time_s:7.1f} s"]
        driver = self.driver
        if driver is not None:
            state = driver.state
            parts.append(state.phase if state.phase != "flying" else f"mode {state.mode}")
            seq = state.current_seq
            parts.append(f"item {'-' if seq is None else seq - 1}/{len(self.request.items) - 1}")
        parts.append(f"alt {truth.alt_msl_m - self.home.alt_msl_m:6.0f} m")
        parts.append(f"{truth.true_airspeed_mps:5.1f} m/s")
        wall = time.monotonic() - self.started_wall
        if wall > 0:
            parts.append(f"{truth.time_s / wall:5.0f}x")
        return " | ".join(parts)

    def _going(self) -> bool:
        if self.child is not None and not self.child.alive:
            self.console.print(f"sitl: ArduPlane exited ({self.child.proc.returncode})")
            return False
        driver = self.driver
        return driver is None or not driver.finished.is_set()

    def stop(self) -> None:
        """Stop the mission thread and ArduPlane's whole process group."""
        if self.driver is not None:
            self.driver.stop()
            self.driver.join(5.0)
        if self.child is not None:
            self.child.stop()
            for line in self.child.tail():
                self.console.print(f"sitl: arduplane.log: {line}", highlight=False, markup=False)


def launch(request: LaunchRequest, console: Console | None = None) -> int:
    """Run the one-command flight (module docstring); the exit status."""
    console = console or Console(highlight=False)
    with tempfile.TemporaryDirectory(prefix="sitl-ardupilot-") as tmp:
        workdir = request.workdir or Path(tmp)
        hooks = _Launch(request, workdir, console)
        stop = StopFlag()
        cpu0 = time.process_time()
        status = EXIT_INTERRUPTED
        try:
            status = fly(request.run, sys.stdout, stop, hooks)
        finally:
            hooks.stop()  # (every way out: ArduPlane's group is stopped)
        if not request.items:
            return status
        report = _report(request, hooks, status, bool(stop), time.process_time() - cpu0)
        console.print(summary_table(report))
        if request.summary is not None:
            report.write(request.summary)
        return report.exit_status


def _report(
    request: LaunchRequest, hooks: _Launch, status: int, interrupted: bool, cpu_s: float
) -> FlightReport:
    """The built-in main job's FlightReport of an ArduPilot flight."""
    driver = hooks.driver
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
        outcome, reason = Outcome.INCOMPLETE, f"ArduPilot: {driver.error}"
    far = [f"{i} ({hooks.closest_m[i]:.0f} m)" for i in reached_ap if i not in reached]
    if far:
        reason += f"; reached per ArduPilot but not within {REACH_TOLERANCE_M:.0f} m: " + ", ".join(
            far
        )
    world = hooks.world
    sim_s = 0.0 if world is None else world.time_s
    wall_s = time.monotonic() - hooks.started_wall
    state = None if driver is None else driver.state
    return FlightReport(
        outcome=outcome.value,
        exit_status=EXIT_STATUS[outcome],
        reason=reason,
        mission=None if request.mission is None else str(request.mission),
        aircraft=request.run.aircraft.name,
        seed=request.run.seed,
        start="air" if request.run.air_start else "runway",
        sim_time_s=sim_s,
        wall_time_s=wall_s,
        cpu_time_s=cpu_s,
        speedup=sim_s / wall_s if wall_s > 0 else None,
        steps=hooks._steps,
        items_total=len(hooks.expected),
        items_reached=reached,
        items_missing=missing,
        distance_flown_m=hooks.distance_m,
        cross_track_max_m=_max_abs(state.xtrack_errors_m if state else []),
        cross_track_rms_m=_rms(state.xtrack_errors_m if state else []),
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
            "autopilot": "ardupilot",
            "binary": str(request.binary),
            "params": str(request.params),
            "closest_approach_m": {str(i): _finite(d) for i, d in hooks.closest_m.items()},
        },
    )


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _max_abs(values: Sequence[float]) -> float | None:
    return max((abs(v) for v in values), default=None)


def _rms(values: Sequence[float]) -> float | None:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else None


def params_file(profile: str) -> Path:
    """The profile's ArduPlane parameter file (ValueError if the repository has none)."""
    path = PARAMS_DIR / f"{profile}.parm"
    if not path.is_file():
        raise ValueError(f"no ArduPlane parameters for {profile!r} ({path} missing)")
    return path


def launch_from_args(args: argparse.Namespace) -> int:
    """``sitl fly --autopilot ardupilot --ardupilot BIN`` from parsed arguments."""
    binary = Path(args.ardupilot)
    if not (binary.is_file() and os.access(binary, os.X_OK)):
        raise ValueError(f"--ardupilot {binary}: not an executable file")
    args.speed = args.speed or "1"
    run = request_from_args(args)
    items: tuple[MissionItem, ...] = ()
    mission_path = None
    if args.mission is not None:
        mission_path = Path(args.mission)
        mission = load_mission(mission_path)  # (MissionFileError: a named bad file)
        items = tuple(mission.items)
        home = mission.home or (run.lat_deg, run.lon_deg, run.field_elevation_m)
        heading = mission_heading_deg(items, LocalFrame(*home))
        run = replace(
            run,
            lat_deg=home[0],
            lon_deg=home[1],
            field_elevation_m=home[2],
            heading_deg=run.heading_deg if heading is None else heading,
            duration_s=run.duration_s or DEFAULT_MISSION_DURATION_S,
        )
    speedup = run.speed if math.isfinite(run.speed) else MAX_SPEEDUP
    run = replace(run, speed=math.inf)  # ArduPilot paces (its --speedup)
    request = LaunchRequest(
        run=run,
        binary=binary.resolve(),
        params=params_file(run.aircraft.name),
        instance=args.instance,
        mission=mission_path,
        items=items,
        summary=None if args.summary is None else Path(args.summary),
        speedup=speedup,
        workdir=Path(args.record).resolve().parent / "ardupilot" if args.record else None,
    )
    return launch(request)


MAX_SPEEDUP = 100.0  # --speed max: ArduPilot's --speedup (it needs a number)
