"""``sitl fly --autopilot px4``: the world flown by PX4 over the simulator link.

The runner owns the clock policy: it steps the world, sends HIL_SENSOR every step
(HIL_GPS with each GPS reading, HIL_STATE_QUATERNION at the interval PX4 asked
for), free-runs (at most at real time) until PX4's first HIL_ACTUATOR_CONTROLS
and then, while PX4 is armed, waits for the answer to each HIL_SENSOR for at most
``lockstep_timeout_s`` (Gazebo's lesson: a short wait, never a long one; see
``Lockstep`` for what a timeout leaves behind). Pacing: ``speed`` times real time,
or as fast as possible (``math.inf``).

The run ends when PX4 leaves (or stops reading: bridge.px4.link's send timeout, said
on stderr), at ``duration_s``, at a crash, or at SIGINT (Ctrl-C) / SIGTERM, which
stop it after the step (bridge.run.stop): however it ends, the link is closed, the
recording flushed and closed, and the stats printed. Exit status 0 (ended, stopped
by a signal or PX4 gone), 1 crash, 130 (EXIT_INTERRUPTED) for a second Ctrl-C.
"""

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass, replace
from typing import IO, TYPE_CHECKING, Any

from bridge.px4.hil_messages import (
    SensorLatch,
    hil_gps_values,
    hil_sensor_values,
    hil_state_quaternion_values,
    time_usec,
)
from bridge.px4.link import (
    BASE_PORT,
    DEFAULT_BAUD,
    SEND_TIMEOUT_S,
    Px4DisconnectedError,
    Px4Link,
    Px4SendTimeoutError,
)
from bridge.run.hooks import RunHooks
from bridge.run.pacer import Pacer
from bridge.run.stop import EXIT_INTERRUPTED, StopFlag, stop_on_signals
from sitl.environment.conditions import Environment
from sitl.model.state import Controls
from sitl.profile.actuators import ChannelMixer, NonFiniteControlsError
from sitl.profile.aircraft import AircraftProfile, load_aircraft
from sitl.sensors import SensorSuiteConfig
from sitl.sim.openloop import SimulateRequest, initial_condition
from sitl.sim.simulation import SITL_DT_S, CrashError, NonFiniteStateError, SimulationConfig
from sitl.sim.world import World, WorldConfig

if TYPE_CHECKING:
    from bridge.recording.recorder import TlogRecorder
    from bridge.run.views import RunViews

# Default home: Albuquerque Double Eagle II (KAEG), runway 04, WGS-84.
HOME_LAT_DEG = 35.1452
HOME_LON_DEG = -106.7953
HOME_ELEVATION_M = 1779.0
HOME_HEADING_DEG = 40.0
AIR_START_HEIGHT_M = 300.0  # above the field
AIR_START_SPEED_MPS = 44.0
# The circle the page draws for a loiter: PX4's NAV_LOITER_RAD default [m] (PX4 v1.17's
# navigator parameters).
PX4_LOITER_RADIUS_M = 80.0
LOCKSTEP_TIMEOUT_S = 0.010
# Until PX4's first answer the simulator runs at most at real time (as Gazebo does): at
# --speed max a PX4 (or client) that takes seconds to start would come up to a backlog
# of thousands of HIL_SENSORs and lockstep would start with a timeout.
FREE_RUN_SPEED = 1.0
EXIT_DEPARTED = 1
# While waiting for PX4 to connect, the stop flag is looked at this often [s]: a
# signal ends the wait within it.
STOP_CHECK_S = 0.1


def speed_factor(text: str | None) -> float:
    """``--speed`` (1, N or max) or PX4_SIM_SPEED_FACTOR -> factor (inf: as fast as possible)."""
    text = text if text is not None else os.environ.get("PX4_SIM_SPEED_FACTOR", "1")
    if text.strip().lower() == "max":
        return math.inf
    value = float(text)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"speed must be > 0 or 'max', got {text!r}")
    return value


@dataclass(frozen=True)
class LinkRequest:
    """What a link runner's request holds alike (PX4's ``FlyRequest``, ArduPilot's)."""

    aircraft: AircraftProfile
    host: str = "127.0.0.1"
    air_start: bool = False
    duration_s: float | None = None  # None: until the autopilot leaves or a signal
    seed: int = 0
    lat_deg: float = HOME_LAT_DEG
    lon_deg: float = HOME_LON_DEG
    heading_deg: float = HOME_HEADING_DEG
    field_elevation_m: float = HOME_ELEVATION_M
    # tlog path (bridge.recording.recorder): config, controls, truth, events
    record: str | None = None
    # --web and --flightgear (bridge.run.views), as parsed; None: neither
    views_args: argparse.Namespace | None = None


@dataclass(frozen=True)
class FlyRequest(LinkRequest):
    """Everything ``sitl fly --autopilot px4`` needs, validated."""

    port: int = BASE_PORT
    speed: float = 1.0
    lockstep_timeout_s: float = LOCKSTEP_TIMEOUT_S
    send_timeout_s: float = SEND_TIMEOUT_S  # PX4 not reading for this long is disconnected
    device: str | None = None  # serial device for HITL instead of the TCP server
    baud: int = DEFAULT_BAUD


def parse_device(text: str) -> tuple[str, int]:
    """``/dev/ttyX[:BAUD]`` -> (device, baud [bit/s])."""
    device, sep, baud_text = text.rpartition(":")
    if not sep or not baud_text.isdigit():
        return text, DEFAULT_BAUD
    return device, int(baud_text)


def build_world(request: LinkRequest) -> tuple[World, Controls]:
    """The world at home: at rest on the runway, or in trimmed flight above it."""
    environment = Environment(ground_alt_m=request.field_elevation_m)
    start = SimulateRequest(
        aircraft=request.aircraft,
        duration_s=1.0,
        config=SimulationConfig(dt_s=SITL_DT_S, integrator="rk4"),
        environment=environment,
        airspeed_mps=AIR_START_SPEED_MPS,
        alt_m=request.field_elevation_m + AIR_START_HEIGHT_M,
        lat_deg=request.lat_deg,
        lon_deg=request.lon_deg,
        heading_deg=request.heading_deg,
        trimmed=request.air_start,
        runway=not request.air_start,
    )
    state, controls = initial_condition(start)
    world = World(
        WorldConfig(
            aircraft=request.aircraft,
            environment=environment,
            start=state,
            simulation=start.config,
            sensors=SensorSuiteConfig(),
            seed=request.seed,
        )
    )
    return world, controls


# PX4 v1.17's TECS starts before EKF2 has its altitude origin: at a high field its
# altitude reference starts near 0 m and creeps up, and the takeoff ends in a dive
# (seen here: a wingtip strike at t = 126 s from KAEG). Above this elevation [m] say so.
HIGH_FIELD_M = 500.0
HIGH_FIELD_HINT = (
    "sitl: note: the field is at {elevation:.0f} m; switch PX4 to manual for a second "
    "before takeoff (commander mode manual) so that its TECS starts at the field's altitude"
)


def _say(out: IO[str], text: str) -> None:
    print(text, file=out, flush=True)


def fly(
    request: FlyRequest,
    out: IO[str] | None = None,
    stop: StopFlag | None = None,
    hooks: RunHooks | None = None,
) -> int:
    """Serve one PX4 session (module docstring); the exit status.

    SIGINT and SIGTERM stop it from the start to the printed stats (bridge.run.stop).
    ``hooks``: a launcher's (bridge.run.hooks; bridge.px4.launch).
    """
    out = out or sys.stdout
    stop = stop if stop is not None else StopFlag()
    try:
        with stop_on_signals(stop):
            return _serve(request, out, stop, hooks)
    except KeyboardInterrupt:  # a second Ctrl-C: closed and flushed on the way out
        _say(sys.stderr, "sitl: interrupted again: stopped at once")
        return EXIT_INTERRUPTED


def _serve(request: FlyRequest, out: IO[str], stop: StopFlag, hooks: RunHooks | None = None) -> int:
    """Open the link (and the recorder), fly the session, close both, print the stats."""
    world, controls = build_world(request)
    if request.device is not None:
        link = Px4Link.serial(request.device, request.baud, request.send_timeout_s)
        _say(out, f"sitl: serial HITL on {request.device} at {request.baud} baud")
    else:
        link = Px4Link(request.host, request.port, request.send_timeout_s)
        _say(out, f"sitl: listening for PX4 on {link.host}:{link.port}")
    if not request.air_start and request.field_elevation_m > HIGH_FIELD_M:
        _say(out, HIGH_FIELD_HINT.format(elevation=request.field_elevation_m))
    from bridge.recording.recorder import open_link_recording

    try:
        recorder = open_link_recording(
            request.record, world.config, "px4", lambda line: _say(out, line)
        )
    except ValueError:
        link.close()
        raise
    ended = 0
    views = None
    try:
        views = _views(request, out)
        if hooks is not None:
            hooks.bound(link)
        if _accept(link, stop, hooks):
            _say(out, "sitl: PX4 connected")
            ended = _loop(request, world, link, controls, out, recorder, stop, hooks, views)
        elif not stop:
            _say(out, "sitl: PX4 never connected; run ended")
        else:
            _say(out, f"sitl: {stop.name} before PX4 connected; run ended")
    finally:
        link.close()
        if recorder is not None:
            recorder.close()
        if views is not None:
            views.close()
        _say(out, f"sitl: stats {link.stats.line()}")
    return ended


def _views(request: FlyRequest, out: IO[str]) -> "RunViews | None":
    """The page and FlightGear output the arguments ask for (bridge.run.views)."""
    from bridge.run.views import views_of

    return views_of(
        request, loiter_radius_m=PX4_LOITER_RADIUS_M, source="px4", say=lambda line: _say(out, line)
    )


def _accept(link: Px4Link, stop: StopFlag, hooks: RunHooks | None = None) -> bool:
    """Wait for PX4 to connect until a signal (or the hooks give up); True when connected."""
    while not link.accept(STOP_CHECK_S):
        if stop or (hooks is not None and not hooks.idle()):
            return False
    return True


def _loop(
    request: FlyRequest,
    world: World,
    link: Px4Link,
    controls: Controls,
    out: IO[str],
    recorder: "TlogRecorder | None" = None,
    stop: StopFlag | None = None,
    hooks: RunHooks | None = None,
    views: "RunViews | None" = None,
) -> int:
    """Step, send, pace, wait until the end (or ``stop`` is set); returns the exit status.

    With a recorder, each step's controls, the truth at its rate and the world's
    events go to the tlog; the controls flown are then float32-rounded (as PX4 sent
    them and as the tlog carries them) so that the recording replays exactly.
    The per-step path builds no message dicts and formats nothing; the wait for
    PX4 and what a timeout leaves behind are ``Lockstep``'s.
    """
    if recorder is not None:
        controls = controls.float32()
    stop = stop if stop is not None else StopFlag()
    latch = SensorLatch()
    simulation = world.simulation
    dt_s = world.config.simulation.dt_s
    end_s = math.inf if request.duration_s is None else request.duration_s - 0.5 * dt_s
    mixer = ChannelMixer(request.aircraft.actuators)
    stats = link.stats
    lockstep = Lockstep(request.lockstep_timeout_s)
    paced = math.isfinite(request.speed)
    anchored = False
    applied = 0  # HIL_ACTUATOR_CONTROLS already turned into controls
    next_state_s = 0.0
    # paced: from the start; unpaced: at FREE_RUN_SPEED until PX4's first answer,
    # from the step where free-running starts
    pacer = Pacer(request.speed if paced else FREE_RUN_SPEED)
    pacer.start(world.time_s)
    steps = 0
    try:
        while simulation.time_s < end_s and stop.signal is None:
            readings = world.step(controls)
            steps += 1
            if recorder is not None:
                recorder.record_world(world, controls)
            if views is not None:
                views.after_step(world, controls, {"mode": "PX4", "armed": link.armed})
            latch.update(readings)
            now_s = simulation.time_s
            answers_before = stats.actuator_controls
            link.send_hil_sensor(hil_sensor_values(now_s, latch))
            for gps in latch.gps:
                link.send_hil_gps(hil_gps_values(now_s, gps))
            if link.state_interval_us is not None and now_s >= next_state_s - 1e-9:
                link.send_hil_state_quaternion(hil_state_quaternion_values(simulation.truth()))
                # keep the phase (5000 us on 4000 us steps averages 200 Hz)
                next_state_s = max(next_state_s + link.state_interval_us * 1e-6, now_s)
            link.flush()
            free_run = answers_before == 0 and not paced  # (before PX4's first answer)
            if free_run and not anchored:
                anchored = True
                pacer.start(now_s)
            if paced or free_run:
                due = pacer.due(now_s)  # (waiting on the link: PX4's answers come in meanwhile)
                while (remaining := due - time.monotonic()) > 0.0:
                    link.poll(remaining)
                    if free_run and stats.actuator_controls:  # PX4 is there: no more wait
                        break
            if answers_before > 0 and link.armed:
                lockstep.wait(link, time_usec(now_s))
            else:
                link.poll(0.0)
            if stats.actuator_controls > applied:
                applied = stats.actuator_controls
                try:
                    controls = mixer(link.channels)
                    if recorder is not None:
                        controls = controls.float32()
                except NonFiniteControlsError as error:
                    stats.rejected_controls += 1
                    if stats.rejected_controls == 1:
                        _say(out, f"sitl: t = {now_s:.3f} s: {error}; previous controls held")
            if hooks is not None and not hooks.after_step(world):
                break
    except Px4DisconnectedError as why:
        if isinstance(why, Px4SendTimeoutError):
            _say(sys.stderr, f"sitl: warning: t = {world.time_s:.3f} s: {why}; disconnected")
        _say(out, f"sitl: PX4 disconnected at t = {world.time_s:.3f} s ({why}); run ended")
        report_end(world, controls, steps, out)
        return 0
    except (CrashError, NonFiniteStateError) as error:
        _say(out, f"sitl: error: {error}")
        report_end(world, controls, steps, out)
        return EXIT_DEPARTED
    if stop:
        _say(out, f"sitl: {stop.name} at t = {world.time_s:.3f} s; run ended")
    elif simulation.time_s >= end_s:
        _say(out, f"sitl: duration reached at t = {world.time_s:.3f} s")
    else:
        _say(out, f"sitl: run ended by its launcher at t = {world.time_s:.3f} s")
    report_end(world, controls, steps, out)
    return 0


class Lockstep:
    """The wait for PX4's answer to each HIL_SENSOR, and what a timeout leaves behind.

    A wait lasts at most ``timeout_s`` [s], then the step goes on (Gazebo's short
    wait, never a long one). Which HIL_ACTUATOR_CONTROLS answers which sensor:

    - PX4 SITL stamps its answer with its clock, which is the time_usec of the last
      HIL_SENSOR it took (simulator_mavlink sets its clock from it): once an answer
      is seen to carry the time_usec of the sensor it was waited for, each wait is
      for an answer stamped at least this sensor's time. A late answer then never
      stands in for a newer one and a missing one costs its own timeout only.
    - Otherwise (a peer that stamps its own clock, as a HITL board, or nothing),
      answers are counted: ``sent - backlog`` in all, ``backlog`` being the answers
      given up on. A timeout gives up every answer outstanding; those may be late
      (PX4 was slow: given up for good they would leave it that many steps behind
      for the rest of the run) or never come (PX4 took two sensors in one cycle and
      answered once). So after a timeout each step waits for one answer more than
      the last (the backlog shrinks by one a step) until it is 0; a wait that
      shrank it and timed out means the answers were not coming: shrinking pauses
      for 1, 2, 4, ... steps after each such timeout (a lost answer costs a few
      timeouts in a whole run, not one a step; a late one is caught up on).
    """

    def __init__(self, timeout_s: float) -> None:
        """Wait at most ``timeout_s`` [s] for an answer."""
        self.timeout_s = timeout_s
        self.stamped = False  # PX4's answers carry the time_usec of the sensor they answer
        self.backlog = 0  # answers given up on (counting)
        self._pause = 0  # steps before the backlog shrinks again
        self._pause_after_miss = 1  # the next pause (doubles after each missed catch-up)

    def wait(self, link: Px4Link, time_usec: int) -> bool:
        """Wait for the answer to the last HIL_SENSOR sent (at ``time_usec``); False: timeout."""
        stats = link.stats
        if self.stamped:
            if link.wait_for_answer_time(time_usec, self.timeout_s):
                return True
            stats.lockstep_timeouts += 1
            return False
        shrinking = self.backlog > 0 and self._pause == 0
        if shrinking:
            self.backlog -= 1
        elif self._pause > 0:
            self._pause -= 1
        wanted = stats.hil_sensor_sent - self.backlog  # answers in all
        if link.wait_for_actuators(wanted - 1, self.timeout_s):
            if self.backlog == 0:
                self._pause_after_miss = 1
                # the answer to this very sensor: PX4's clock is ours
                self.stamped = link.answer_time_usec == time_usec
            return True
        stats.lockstep_timeouts += 1
        self.backlog = stats.hil_sensor_sent - stats.actuator_controls
        if shrinking:  # the answers given up on were not coming: pause, longer each time
            self._pause = self._pause_after_miss
            self._pause_after_miss *= 2
        return False


def report_end(world: World, controls: Controls, steps: int, out: IO[str]) -> None:
    """Print the last step's time and controls (a link runner's closing line)."""
    c = replace(controls)
    _say(
        out,
        f"sitl: steps={steps} t_s={world.time_s:.3f} last controls aileron={c.aileron:.4f} "
        f"elevator={c.elevator:.4f} rudder={c.rudder:.4f} throttle={c.throttle:.4f}",
    )


def fly_from_args(args: argparse.Namespace) -> int:
    """Run ``sitl fly`` from parsed arguments; ValueError names a bad one."""
    return fly(request_from_args(args))


def link_request_fields(args: argparse.Namespace) -> dict[str, Any]:
    """The fields of ``sitl fly`` both link runners' requests take alike (PX4's, ArduPilot's).

    The aircraft, the bind address, the start (home, heading, air or runway), the
    duration, the seed, ``--record`` and the views' arguments. ValueError: a bad one.
    """
    if args.instance < 0:
        raise ValueError(f"--instance must be >= 0, got {args.instance}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be > 0 s, got {args.duration}")
    return {
        "aircraft": load_aircraft(args.aircraft),
        "host": args.bind,
        "air_start": args.air_start,
        "duration_s": args.duration,
        "seed": args.seed,
        "lat_deg": HOME_LAT_DEG if args.lat is None else args.lat,
        "lon_deg": HOME_LON_DEG if args.lon is None else args.lon,
        "heading_deg": HOME_HEADING_DEG if args.heading is None else args.heading,
        "field_elevation_m": HOME_ELEVATION_M
        if args.field_elevation is None
        else args.field_elevation,
        "record": getattr(args, "record", None),
        "views_args": args,
    }


def request_from_args(args: argparse.Namespace) -> FlyRequest:
    """The FlyRequest of parsed ``sitl fly --autopilot px4`` arguments (ValueError: bad one)."""
    fields = link_request_fields(args)
    if not (math.isfinite(args.lockstep_timeout) and args.lockstep_timeout > 0):
        raise ValueError("--lockstep-timeout must be > 0 s")
    device, baud = parse_device(args.device) if args.device else (None, DEFAULT_BAUD)
    return FlyRequest(
        **fields,
        port=args.port if args.port is not None else BASE_PORT + args.instance,
        speed=speed_factor(args.speed),
        lockstep_timeout_s=args.lockstep_timeout,
        device=device,
        baud=baud,
    )
