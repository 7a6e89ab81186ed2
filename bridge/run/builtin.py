"""``sitl fly`` with the built-in autopilot: the runner that owns the clock.

The runner builds the start (``build_start``), a ``FlightLoop`` and the services
(the MAVLink vehicle for ground stations and SDKs, the tlog recorder, MQTT), then
repeats until the flight ends:

    loop.step_update() -> every service's after_step(loop) -> completion check
    -> progress line -> pacing (--speed: 1 real time, N times, max)

``step_update`` flies to the autopilot's next update (its loop rate, 50 Hz: five
physics steps at 250 Hz) in one batch; with a recorder (which writes the controls of
every physics step) the runner steps one physics step at a time (``loop.step``):
the flight is the same either way, bit for bit (sitl.autopilot.flight.loop.FlightLoop).

With a mission it ends when the mission is over (bridge.run.summary's end states),
at --duration, at a crash, or at Ctrl-C / SIGTERM; without one it serves ground
stations until a signal (or --duration). A signal stops the flight after the step
(bridge.run.stop: the handlers are in place from the start to the printed summary; a
second Ctrl-C stops at once, exit 130). Services are closed in a ``finally``, so a
recording is flushed however the run ends. Controls are rounded to float32
before they are flown: MAVLink carries float32, and a recorded flight then
replays exactly.

The start: with a mission that begins with NAV_TAKEOFF, at rest on the runway at
the mission's home (heading to the take-off point or the first waypoint); with
any other mission in the air over the home, trimmed at the cruise airspeed, at
the first waypoint's altitude, heading for it. Without a mission: on the runway
at --lat/--lon (default Double Eagle II, KAEG), disarmed in MANUAL for a ground
station to command, or with --air-start 300 m above it loitering.
"""

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from rich.console import Console

from bridge.run.pacer import Pacer
from bridge.run.progress import FlightProgress, summary_table
from bridge.run.service import Service
from bridge.run.stop import EXIT_INTERRUPTED, StopFlag, stop_on_signals
from bridge.run.summary import CompletionWatch, FlightReport, flight_report
from sitl.autopilot.flight.landing import LandingWatch
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import NAV_COMMANDS, Command, MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import AutopilotParams, params_for
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import AircraftProfile, load_aircraft
from sitl.sensors import SensorSuiteConfig, load_sensor_config
from sitl.sim.faults import ScheduledFault
from sitl.sim.openloop import SimulateRequest, initial_condition
from sitl.sim.simulation import SITL_DT_S, SimulationConfig
from sitl.sim.world import WorldConfig

# Default home without a mission: Albuquerque Double Eagle II (KAEG), runway 04
# (the same as ``sitl fly --autopilot px4``, bridge.px4.run).
HOME_LAT_DEG = 35.1452
HOME_LON_DEG = -106.7953
HOME_ELEVATION_M = 1779.0
HOME_HEADING_DEG = 40.0
AIR_START_HEIGHT_M = 300.0  # without a mission, --air-start: above the field [m]
# Ground stations and SDKs, as PX4 sends to them (docs/PROTOCOL.md section 2).
DEFAULT_GCS = ("udpout:127.0.0.1:14550",)
DEFAULT_SDK = ("udpout:127.0.0.1:14540",)
NO_LINK = "none"  # --gcs none / --sdk none: not that default
MAVLINK_COMPID = 1  # MAV_COMP_ID_AUTOPILOT1
# With a mission and no --duration: give up after this much simulated time [s].
DEFAULT_MISSION_DURATION_S = 3600.0
# Check the end states and draw the progress every this many physics steps (0.1 s at
# 250 Hz).
CHECK_EVERY_STEPS = 25
# A first waypoint nearer than this [m] to home gives no heading: use the next one.
MIN_HEADING_DISTANCE_M = 1.0


@dataclass(frozen=True)
class MissionPlan:
    """A mission to fly: its items (alt above home [m]), home and where it came from."""

    items: tuple[MissionItem, ...]
    home: LocalFrame
    source: str | None = None


@dataclass(frozen=True)
class BuiltinRequest:
    """Everything ``sitl fly --autopilot builtin`` needs, validated."""

    aircraft: AircraftProfile
    mission: MissionPlan | None = None
    speed: float = 1.0  # x real time; math.inf: as fast as possible
    duration_s: float | None = None  # None: the mission's default, or for ever
    seed: int = 0
    wind: SteadyWind = field(default_factory=SteadyWind)
    turbulence: str | None = None
    faults: tuple[ScheduledFault, ...] = ()
    use_truth: bool = False  # the autopilot flies on ground truth, not its estimator
    runway: bool | None = None  # None: from the mission (NAV_TAKEOFF first)
    lat_deg: float = HOME_LAT_DEG
    lon_deg: float = HOME_LON_DEG
    heading_deg: float | None = None  # None: from the mission, else HOME_HEADING_DEG
    field_elevation_m: float = HOME_ELEVATION_M
    summary_path: str | None = None
    progress: bool | None = None  # None: live line on a terminal, plain lines otherwise
    sensors: SensorSuiteConfig | None = None  # None: the default sensors (sitl.sensors)


@dataclass(frozen=True)
class Start:
    """Where and how the flight starts."""

    world: WorldConfig
    home: LocalFrame
    controls: Controls  # held until the estimator has settled
    runway: bool
    mode: Mode
    armed: bool


def _first_nav(items: Sequence[MissionItem]) -> MissionItem | None:
    return next((item for item in items if item.command in NAV_COMMANDS), None)


def starts_on_runway(items: Sequence[MissionItem]) -> bool:
    """A mission whose first NAV item is a NAV_TAKEOFF starts on the runway."""
    first = _first_nav(items)
    return first is not None and first.command == Command.NAV_TAKEOFF


def mission_heading_deg(items: Sequence[MissionItem], home: LocalFrame) -> float | None:
    """Bearing [deg true] from home to the first item with a position away from home."""
    for item in items:
        if item.command not in NAV_COMMANDS or not (item.lat_deg or item.lon_deg):
            continue
        north, east = home.to_ne(item.lat_deg, item.lon_deg)
        if math.hypot(north, east) >= MIN_HEADING_DISTANCE_M:
            return math.degrees(math.atan2(east, north)) % 360.0
    return None


def first_altitude_rel_m(items: Sequence[MissionItem]) -> float | None:
    """The first NAV item's altitude above home [m] (None: no NAV item with one)."""
    for item in items:
        if item.command in NAV_COMMANDS and item.command != Command.NAV_RETURN_TO_LAUNCH:
            return item.alt_m
    return None


def build_start(request: BuiltinRequest, params: AutopilotParams) -> Start:
    """The world at the start, the home, the held controls, the mode and arming."""
    mission = request.mission
    items = mission.items if mission is not None else ()
    if mission is not None:
        home = mission.home
    else:
        home = LocalFrame(request.lat_deg, request.lon_deg, request.field_elevation_m)
    runway = request.runway
    if runway is None:  # a mission's first NAV item decides; without one: the runway
        runway = starts_on_runway(items) if mission is not None else True
    heading = request.heading_deg
    if heading is None:
        heading = mission_heading_deg(items, home) if items else None
    if heading is None:
        heading = HOME_HEADING_DEG
    if runway:
        alt_m = home.alt_msl_m
    elif mission is not None:
        first_alt = first_altitude_rel_m(items)
        alt_m = home.alt_msl_m + (first_alt if first_alt is not None else AIR_START_HEIGHT_M)
    else:
        alt_m = home.alt_msl_m + AIR_START_HEIGHT_M
    environment = Environment(ground_alt_m=home.alt_msl_m)
    simulation = SimulationConfig(dt_s=SITL_DT_S, integrator="rk4")
    state, controls = initial_condition(
        SimulateRequest(
            aircraft=request.aircraft,
            duration_s=1.0,
            config=simulation,
            environment=environment,
            airspeed_mps=params.cruise_airspeed_mps,
            alt_m=alt_m,
            lat_deg=home.lat_deg,
            lon_deg=home.lon_deg,
            heading_deg=heading,
            trimmed=not runway,
            runway=runway,
            steady_wind=request.wind,
        )
    )
    if runway:
        controls = Controls(brake=1.0)  # engine idling, brakes on until the autopilot flies
    world = WorldConfig(
        aircraft=request.aircraft,
        environment=environment,
        start=state,
        simulation=simulation,
        steady_wind=request.wind,
        turbulence=request.turbulence,
        faults=request.faults,
        sensors=request.sensors if request.sensors is not None else SensorSuiteConfig(),
        seed=request.seed,
    )
    if mission is not None:
        mode, armed = Mode.AUTO, True
    elif runway:
        mode, armed = Mode.MANUAL, False  # ArduPlane boots in MANUAL; a GCS arms it
    else:
        mode, armed = Mode.LOITER, True
    return Start(world, home, controls.float32(), runway, mode, armed)


def build_loop(request: BuiltinRequest) -> tuple[FlightLoop, Start]:
    """The FlightLoop of a request, flying float32 controls."""
    params = params_for(request.aircraft.name)
    start = build_start(request, params)
    items = request.mission.items if request.mission is not None else ()
    loop = FlightLoop(
        start.world,
        items,
        params,
        use_truth=request.use_truth,
        home=start.home,
        initial_controls=start.controls,
        mode=start.mode,
        float32_controls=True,
    )
    loop.autopilot.armed = start.armed
    return loop, start


ServiceFactory = Callable[[FlightLoop], Sequence[Service]]


def close_all(services: Sequence[Service]) -> None:
    """Close every service, even when one fails; then raise the first failure."""
    failure: BaseException | None = None
    for service in services:
        try:
            service.close()
        except BaseException as error:  # the others must close too
            failure = failure or error
    if failure is not None:
        raise failure


def records_every_step(services: Sequence[Service]) -> bool:
    """True when a service must see every physics step: the tlog recorder.

    (bridge.recording.recorder writes the controls of every step it is shown; it is imported
    only when a recording is asked for, so without it in sys.modules there is none.)
    """
    recorder = sys.modules.get("bridge.recording.recorder")
    return recorder is not None and any(isinstance(s, recorder.TlogRecorder) for s in services)


def run(
    request: BuiltinRequest,
    make_services: ServiceFactory | None = None,
    out: IO[str] | None = None,
    stop: StopFlag | None = None,
) -> FlightReport:
    """Fly a request to its end (module docstring); the report, also printed.

    ``make_services(loop)`` builds the services once the loop exists, before its
    first step (the recorder writes the start); they are closed at the end however
    it ends. ``stop`` (a StopFlag) ends the flight after the step in which it is set;
    SIGINT and SIGTERM set it from the start to the printed summary (bridge.run.stop),
    so a signal never cuts the services' closing or the summary short.
    """
    stop = stop if stop is not None else StopFlag()
    with stop_on_signals(stop):
        return _run(request, make_services, out, stop)


def _run(
    request: BuiltinRequest,
    make_services: ServiceFactory | None,
    out: IO[str] | None,
    stop: StopFlag,
) -> FlightReport:
    """``run`` with its signal handlers in place."""
    console = Console(  # --progress: the live line (and colours) even without a terminal
        file=out or sys.stdout, highlight=False, force_terminal=True if request.progress else None
    )
    loop, start = build_loop(request)
    services: Sequence[Service] = make_services(loop) if make_services is not None else ()
    mission = request.mission
    items = mission.items if mission is not None else ()
    watch = CompletionWatch(items) if mission is not None else None
    landing = LandingWatch()
    duration = request.duration_s
    if duration is None and mission is not None:
        duration = DEFAULT_MISSION_DURATION_S
    n_steps = math.inf if duration is None else round(duration / loop.dt_s)
    pacer = Pacer(request.speed)
    progress = FlightProgress(console, live=request.progress)
    per_step = records_every_step(services)
    next_check = CHECK_EVERY_STEPS
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        with progress:
            pacer.start(loop.time_s)
            while loop.steps < n_steps and not stop:
                if per_step:
                    going = loop.step()
                else:  # (to the next update, check or end: each is met exactly)
                    going = loop.step_update(int(min(n_steps, next_check) - loop.steps))
                landing.check(loop)
                if not going:
                    break
                for service in services:
                    service.after_step(loop)
                if loop.steps >= next_check:
                    next_check += CHECK_EVERY_STEPS
                    if watch is not None and watch.check(loop):
                        break
                    progress.update(loop)
                pacer.wait(loop.time_s)
            progress.update(loop)
    finally:
        wall_s, cpu_s = time.perf_counter() - wall0, time.process_time() - cpu0
        close_all(services)
    report = flight_report(
        loop,
        items=loop.autopilot.mission_items,  # as flown: a ground station may upload one
        has_mission=mission is not None,
        interrupted=bool(stop),
        end_state=None if watch is None else watch.end_state,
        wall_s=wall_s,
        cpu_s=cpu_s,
        mission=None if mission is None else mission.source,
        start="runway" if start.runway else "air",
        seed=request.seed,
        settings=_settings(request),
        landing=landing.figures,
    )
    console.print(summary_table(report))
    if request.summary_path is not None:
        report.write(request.summary_path)
        console.print(f"sitl: summary written to {request.summary_path}", markup=False)
    return report


def _settings(request: BuiltinRequest) -> dict[str, Any]:
    """The request's settings for the summary JSON (finite numbers or None)."""
    return {
        "speed": None if not math.isfinite(request.speed) else request.speed,
        "duration_s": request.duration_s,
        "wind_speed_mps": request.wind.speed_mps,
        "wind_from_deg": request.wind.from_deg,
        "turbulence": request.turbulence,
        "faults": [f"{f.name}@{f.time_s:g}" for f in request.faults],
        "use_truth": request.use_truth,
    }


# --- from the command line


def load_plan(path: str) -> MissionPlan:
    """A mission file (.plan or QGC WPL 110) as a MissionPlan; MissionFileError names it."""
    from sitl.autopilot.mission.files import load_mission
    from sitl.autopilot.mission.mission_file import MissionFileError

    if not Path(path).is_file():
        raise MissionFileError(path, None, "no such file")
    mission = load_mission(path)
    if not mission.items:
        raise MissionFileError(path, None, "the mission has no items")
    return MissionPlan(mission.items, mission.local_frame(), str(path))


def _speed(text: str | None) -> float:
    """``--speed`` 1 (the default), N or max -> factor (inf: as fast as possible)."""
    from bridge.px4.run import speed_factor

    try:
        return speed_factor(text if text is not None else "1")
    except ValueError:
        raise ValueError(f"--speed must be a number > 0 or max, got {text!r}") from None


def request_from_args(args: argparse.Namespace) -> BuiltinRequest:
    """A BuiltinRequest from ``sitl fly`` arguments; ValueError names a bad one."""
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration must be > 0 s, got {args.duration}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    runway = True if args.runway else (False if args.air_start else None)
    if args.lat is not None and not -90.0 <= args.lat <= 90.0:
        raise ValueError(f"--lat must be within [-90, 90], got {args.lat}")
    if args.lon is not None and not -180.0 <= args.lon <= 180.0:
        raise ValueError(f"--lon must be within [-180, 180], got {args.lon}")
    mission = load_plan(args.mission) if args.mission else None
    if mission is not None and (args.lat is not None or args.lon is not None):
        raise ValueError("--lat/--lon set the home without a mission; a mission has its own")
    return BuiltinRequest(
        aircraft=load_aircraft(args.aircraft),
        mission=mission,
        speed=_speed(args.speed),
        duration_s=args.duration,
        seed=args.seed,
        wind=args.wind or SteadyWind(),
        turbulence=args.turbulence,
        faults=tuple(args.fail),
        use_truth=args.truth,
        runway=runway,
        lat_deg=HOME_LAT_DEG if args.lat is None else args.lat,
        lon_deg=HOME_LON_DEG if args.lon is None else args.lon,
        heading_deg=args.heading,
        field_elevation_m=HOME_ELEVATION_M
        if args.field_elevation is None
        else args.field_elevation,
        summary_path=args.summary,
        progress=True if args.progress else None,
        sensors=load_sensor_config(args.sensor_config) if args.sensor_config else None,
    )


def endpoint_with_bind(url: str, bind: str) -> str:
    """``udpin:PORT`` / ``tcpin:PORT`` (no host) -> with ``bind`` as the host."""
    scheme, sep, rest = url.partition(":")
    if sep and scheme in ("udpin", "tcpin") and rest.isdigit():
        return f"{scheme}:{bind}:{rest}"
    return url


def link_endpoints(gcs: Sequence[str] | None, sdk: Sequence[str] | None, bind: str) -> list[str]:
    """The vehicle's endpoints: --gcs and --sdk or their defaults, ``none`` left out."""
    urls = (*(gcs or DEFAULT_GCS), *(sdk or DEFAULT_SDK))
    return [endpoint_with_bind(url, bind) for url in urls if url != NO_LINK]


def services_from_args(args: argparse.Namespace, loop: FlightLoop) -> list[Service]:
    """The services the arguments ask for, in the order they are served, each said.

    The vehicle link (bridge.vehicle.vehicle), the recorder (bridge.recording.recorder) and MQTT
    (bridge.mqtt.service) are imported only when asked for. On an error the ones
    already built are closed before it is raised.
    """
    services: list[Service] = []
    try:
        recorder = None
        if args.record:
            from bridge.recording.recorder import TlogRecorder

            recorder = TlogRecorder(args.record, loop, extra={"command": "sitl fly"})
            _say(f"sitl: recording to {args.record}")
        endpoints = [] if args.no_mavlink else link_endpoints(args.gcs, args.sdk, args.bind)
        if endpoints:
            from bridge.mavlink.endpoints import exposure
            from bridge.mavlink.link_policy import DEFAULT_MAX_PEERS, LinkPolicy
            from bridge.mavlink.signing import SigningConfig
            from bridge.vehicle.vehicle import MavlinkVehicle

            key_file = getattr(args, "signing_key", None)
            max_peers = getattr(args, "max_peers", None) or DEFAULT_MAX_PEERS
            vehicle = MavlinkVehicle(
                endpoints,
                sysid=args.sysid,
                compid=MAVLINK_COMPID,
                identity=args.identity,
                frame_sink=None if recorder is None else recorder.record_frame,
                signing=SigningConfig.from_file(key_file) if key_file else None,
                links=LinkPolicy(bind=args.bind, max_peers=max_peers),
            )
            services.append(vehicle)
            signed = " (signed)" if key_file else ""
            _say(f"sitl: MAVLink vehicle {args.sysid} on {', '.join(endpoints)}{signed}")
            for line in filter(None, map(exposure, vehicle.endpoints)):
                print(f"sitl: warning: {line}", file=sys.stderr, flush=True)
        if recorder is not None:
            services.append(recorder)
        if getattr(args, "mqtt", None):
            from bridge.mqtt.service import mqtt_service_from_args

            mqtt = mqtt_service_from_args(args, sysid=args.sysid)
            if mqtt is not None:
                services.append(mqtt)
                _say("sitl: MQTT telemetry to the broker of --mqtt")
        services.extend(view_services(args, loop))
    except BaseException:
        close_all(services)
        raise
    return services


def view_services(args: argparse.Namespace, loop: FlightLoop) -> list[Service]:
    """--web (bridge.web) and --flightgear (bridge.flightgear), each said; [] without them."""
    from bridge.web.options import flightgear_address, web_options

    services: list[Service] = []
    web = web_options(args)
    fg = flightgear_address(args)
    if web is not None:
        from bridge.web.server import WebServer
        from bridge.web.service import WebService, hello

        server = WebServer(web.host, web.port, controls=web.controls, hello=hello()).start()
        try:
            services.append(WebService(server, loop, loop.world.config.aircraft))
        except BaseException:
            server.close()
            raise
        controls = " (controls on)" if web.controls else ""
        _say(f"sitl: web page at {server.url}{controls}")
    if fg is not None:
        from bridge.flightgear.output import FlightGearOutput, FlightGearService

        try:
            services.append(FlightGearService(FlightGearOutput(*fg)))
        except BaseException:
            close_all(services)
            raise
        _say(f"sitl: FlightGear native FDM to {fg[0]}:{fg[1]} (udp)")
    return services


def _say(line: str) -> None:
    print(line, flush=True)


def fly_from_args(args: argparse.Namespace) -> int:
    """Run ``sitl fly --autopilot builtin`` from parsed arguments; the exit status."""
    request = request_from_args(args)

    def make_services(loop: FlightLoop) -> list[Service]:
        try:
            services = services_from_args(args, loop)
        except OSError as error:  # a port in use, a file that cannot be written: named
            raise ValueError(f"cannot open {error.filename or 'a link'}: {error}") from error
        what = request.mission.source if request.mission is not None else "ground stations"
        speed = "max" if not math.isfinite(request.speed) else f"{request.speed:g}x"
        _say(f"sitl: flying {what} with the built-in autopilot at {speed}")
        if request.mission is None:
            _say("sitl: upload a mission, switch to AUTO and arm; Ctrl-C (or SIGTERM) stops")
        return services

    try:
        return run(request, make_services).exit_status
    except KeyboardInterrupt:  # a second Ctrl-C: the services were closed on the way out
        print("sitl: interrupted again: stopped at once", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
