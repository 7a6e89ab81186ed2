"""Open-loop runs: the physics flown under a schedule of control inputs.

This is what ``sitl simulate`` does: build the aircraft, the environment and the
start (trimmed or not), apply the inputs at their times, write one CSV row per step
and print a short summary. No autopilot, no network.
"""

import argparse
import contextlib
import csv
import math
import sys
from dataclasses import dataclass, field, fields, replace
from typing import IO, TYPE_CHECKING

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from sitl import frames
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.model.layout import CONTROL_NAMES
from sitl.model.outputs import (
    O_AIRSPEED,
    O_ALPHA,
    O_BETA,
    O_HEADING,
    O_PITCH,
    O_ROLL,
    O_VD,
    O_VE,
    O_VN,
)
from sitl.model.state import Controls, State
from sitl.profile.aircraft import AircraftProfile, ModelOptions, load_aircraft
from sitl.sensors import SensorSuiteConfig, load_sensor_config
from sitl.sensors.csv_log import SensorCsvWriter
from sitl.sim.faults import ScheduledFault
from sitl.sim.resting import resting_state
from sitl.sim.simulation import (
    BOOK_DT_S,
    SITL_DT_S,
    CrashError,
    NonFiniteStateError,
    Simulation,
    SimulationConfig,
)
from sitl.sim.trim import steady_engine, trim
from sitl.sim.world import World, WorldConfig

if TYPE_CHECKING:
    import _csv

CSV_HEADER = (
    "t_s",
    "lat_deg",
    "lon_deg",
    "alt_m",
    "north_m",
    "east_m",
    "u_mps",
    "v_mps",
    "w_mps",
    "p_radps",
    "q_radps",
    "r_radps",
    "roll_deg",
    "pitch_deg",
    "heading_deg",
    "airspeed_mps",
    "alpha_deg",
    "beta_deg",
    "vn_mps",
    "ve_mps",
    "vd_mps",
    "aileron",
    "elevator",
    "rudder",
    "throttle",
)

EXIT_DEPARTED = 1
# Runs shorter than this many steps finish before a progress bar would help.
PROGRESS_MIN_STEPS = 200_000


@dataclass(frozen=True)
class ControlInput:
    """Set one control to a value from a simulated time [s] on (``NAME=VALUE[@T]``)."""

    name: str
    value: float
    time_s: float = 0.0

    @classmethod
    def parse(cls, text: str) -> "ControlInput":
        """Parse ``NAME=VALUE[@T]``, e.g. ``rudder=0.1@5``."""
        name, sep, rest = text.partition("=")
        if not sep or name not in CONTROL_NAMES:
            raise ValueError(
                f"input {text!r}: expected NAME=VALUE[@T], NAME one of {', '.join(CONTROL_NAMES)}"
            )
        value_text, at, time_text = rest.partition("@")
        try:
            value = float(value_text)
            time_s = float(time_text) if at else 0.0
        except ValueError:
            raise ValueError(f"input {text!r}: VALUE and T must be numbers") from None
        if not (math.isfinite(value) and math.isfinite(time_s) and time_s >= 0.0):
            raise ValueError(f"input {text!r}: VALUE must be finite and T >= 0")
        low = 0.0 if name in ("throttle", "brake") else -1.0
        if not low <= value <= 1.0:
            raise ValueError(f"input {text!r}: {name} must be within [{low:g}, 1]")
        return cls(name, value, time_s)


@dataclass(frozen=True)
class SimulateRequest:
    """Everything ``sitl simulate`` needs, validated."""

    aircraft: AircraftProfile
    duration_s: float
    config: SimulationConfig
    environment: Environment
    airspeed_mps: float
    alt_m: float
    lat_deg: float
    lon_deg: float
    heading_deg: float
    trimmed: bool
    inputs: tuple[ControlInput, ...] = field(default_factory=tuple)
    csv_path: str | None = None
    steady_wind: SteadyWind = field(default_factory=SteadyWind)
    turbulence: str | None = None
    runway: bool = False  # start at rest on the runway (the field at ground_alt_m)
    faults: tuple[ScheduledFault, ...] = ()
    seed: int = 0
    sensors_csv_path: str | None = None
    sensor_config: SensorSuiteConfig = field(default_factory=SensorSuiteConfig)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> "SimulateRequest":
        """Build from parsed command-line arguments; ValueError names a bad one."""
        if not (math.isfinite(args.duration) and args.duration > 0.0):
            raise ValueError(f"--duration must be > 0 s, got {args.duration}")
        if not -90.0 <= args.lat <= 90.0 or not -180.0 <= args.lon <= 180.0:
            raise ValueError("--lat must be within [-90, 90] and --lon within [-180, 180]")
        if not (math.isfinite(args.airspeed) and args.airspeed >= 0.0):
            raise ValueError(f"--airspeed must be >= 0 m/s, got {args.airspeed}")
        if not math.isfinite(args.altitude) or not math.isfinite(args.heading):
            raise ValueError("--altitude and --heading must be finite numbers")
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
        if args.sensor_config and not args.sensors:
            # (an error, not an implied --sensors: that takes the CSV file to write)
            raise ValueError(
                "--sensor-config needs --sensors FILE: the sensors are simulated only to "
                "write their readings there"
            )
        field_elevation = args.field_elevation
        if args.runway and field_elevation is None:
            field_elevation = args.altitude  # on the runway: the altitude is the field's
        if field_elevation is not None and not math.isfinite(field_elevation):
            raise ValueError("--field-elevation must be a finite number")
        dt = (
            args.dt
            if args.dt is not None
            else (BOOK_DT_S if args.integrator == "euler" else SITL_DT_S)
        )
        config = SimulationConfig(
            dt_s=dt, integrator=args.integrator, options=ModelOptions(damping=not args.no_damping)
        )
        return cls(
            aircraft=load_aircraft(args.aircraft),
            duration_s=args.duration,
            config=config,
            environment=Environment(
                atmosphere=args.atmosphere, earth=args.navigator, ground_alt_m=field_elevation
            ),
            airspeed_mps=args.airspeed,
            alt_m=args.altitude,
            lat_deg=args.lat,
            lon_deg=args.lon,
            heading_deg=args.heading,
            trimmed=args.trim,
            inputs=tuple(args.input),
            csv_path=args.csv,
            steady_wind=args.wind or SteadyWind(),
            turbulence=args.turbulence,
            runway=args.runway,
            faults=tuple(args.fail),
            seed=args.seed,
            sensors_csv_path=args.sensors,
            sensor_config=(
                load_sensor_config(args.sensor_config)
                if args.sensor_config
                else SensorSuiteConfig()
            ),
        )


def initial_condition(request: SimulateRequest) -> tuple[State, Controls]:
    """The start: at rest on the runway, trimmed level flight, or level at alpha = 0.

    On the runway the engine idles; in the air the aircraft moves at the true
    airspeed through the air and with the wind over the ground.
    """
    aircraft, options = request.aircraft, request.config.options
    still = replace(request.environment, wind_ned_mps=(0.0, 0.0, 0.0))
    if request.runway:
        rest = resting_state(aircraft, still, request.lat_deg, request.lon_deg, request.heading_deg)
        return steady_engine(aircraft, still, rest, Controls(), options), Controls()
    if request.trimmed:
        t = trim(
            aircraft,
            still,
            airspeed_mps=request.airspeed_mps,
            alt_m=request.alt_m,
            lat_deg=request.lat_deg,
            lon_deg=request.lon_deg,
            heading_deg=request.heading_deg,
            options=options,
        )
        state, controls = t.state, t.controls
    else:
        level = State.level(
            airspeed_mps=request.airspeed_mps,
            alt_m=request.alt_m,
            lat_deg=request.lat_deg,
            lon_deg=request.lon_deg,
            heading_deg=request.heading_deg,
        )
        state, controls = steady_engine(aircraft, still, level, Controls(), options), Controls()
    return _carried_by_the_wind(state, request.steady_wind.ned_mps()), controls


def _carried_by_the_wind(state: State, wind_ned_mps: tuple[float, float, float]) -> State:
    """The same state relative to the air, moving with the wind over the ground."""
    c = frames.quaternion_to_dcm(*state.quaternion)
    wind_u, wind_v, wind_w = frames.ned_to_body(c, *wind_ned_mps)
    return replace(
        state,
        u_mps=state.u_mps + wind_u,
        v_mps=state.v_mps + wind_v,
        w_mps=state.w_mps + wind_w,
    )


def _schedule(inputs: tuple[ControlInput, ...], dt_s: float) -> list[tuple[int, ControlInput]]:
    """Inputs keyed by the first step index at which they hold, in order."""
    keyed = [(math.ceil(i.time_s / dt_s - 1e-9), i) for i in inputs]
    return sorted(keyed, key=lambda pair: pair[0])


def _row(sim: Simulation, controls: Controls) -> list[float]:
    """One CSV row of the current state, in CSV_HEADER order."""
    s = sim.state
    o = sim.outputs()
    return [
        sim.time_s,
        math.degrees(s.lat_rad),
        math.degrees(s.lon_rad),
        s.alt_m,
        s.north_m,
        s.east_m,
        s.u_mps,
        s.v_mps,
        s.w_mps,
        s.p_radps,
        s.q_radps,
        s.r_radps,
        math.degrees(o[O_ROLL]),
        math.degrees(o[O_PITCH]),
        math.degrees(o[O_HEADING]),
        o[O_AIRSPEED],
        math.degrees(o[O_ALPHA]),
        math.degrees(o[O_BETA]),
        o[O_VN],
        o[O_VE],
        o[O_VD],
        controls.aileron,
        controls.elevator,
        controls.rudder,
        controls.throttle,
    ]


def _fly(
    request: SimulateRequest,
    world: World,
    controls: Controls,
    writer: "_csv.Writer | None",
    sensor_writer: SensorCsvWriter | None,
) -> tuple[Controls, RuntimeError | None]:
    """Step through the run; returns the last controls and how it ended early, if it did."""
    sim = world.simulation
    n_steps = math.ceil(request.duration_s / request.config.dt_s - 1e-9)
    pending = _schedule(request.inputs, request.config.dt_s)
    console = Console(stderr=True)
    show = console.is_terminal and n_steps >= PROGRESS_MIN_STEPS
    progress = Progress(
        TextColumn("simulating"),
        BarColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not show,
    )
    with progress:
        task = progress.add_task("sim", total=n_steps)
        for k in range(n_steps):
            while pending and pending[0][0] <= k:
                _, change = pending.pop(0)
                controls = Controls(**{**_as_dict(controls), change.name: change.value})
            try:
                readings = world.step(controls)
            except (NonFiniteStateError, CrashError) as error:
                return controls, error
            if sensor_writer is not None:
                sensor_writer.write(readings)
            if writer is not None:
                writer.writerow(_row(sim, sim.controls))
            if show and k % 1000 == 0:
                progress.update(task, completed=k)
    return controls, None


def _as_dict(controls: Controls) -> dict[str, float]:
    return {f.name: getattr(controls, f.name) for f in fields(controls)}


def build_world(request: SimulateRequest) -> tuple[World, Controls]:
    """The world of a ``sitl simulate`` request and the controls it starts with."""
    start, controls = initial_condition(request)
    world = World(
        WorldConfig(
            aircraft=request.aircraft,
            environment=request.environment,
            start=start,
            simulation=request.config,
            steady_wind=request.steady_wind,
            turbulence=request.turbulence,
            faults=request.faults,
            sensors=request.sensor_config if request.sensors_csv_path else None,
            seed=request.seed,
        )
    )
    return world, controls


def simulate(request: SimulateRequest, out: IO[str] | None = None) -> int:
    """Run ``sitl simulate``; the exit status: 0, or 1 when the model departs or crashes."""
    out = out or sys.stdout
    world, controls = build_world(request)
    sim = world.simulation
    start, start_outputs = sim.state, sim.outputs()
    with contextlib.ExitStack() as stack:
        writer = sensor_writer = None
        if request.csv_path:
            handle = stack.enter_context(open(request.csv_path, "w", newline="", encoding="utf-8"))
            writer = csv.writer(handle)
            writer.writerow(CSV_HEADER)
            writer.writerow(_row(sim, controls))
        if request.sensors_csv_path:
            path = request.sensors_csv_path
            sensor_writer = SensorCsvWriter(
                stack.enter_context(open(path, "w", newline="", encoding="utf-8"))
            )
        controls, ended = _fly(request, world, controls, writer, sensor_writer)
    for event in world.events:
        print(f"t = {event.time_s:8.3f} s  {event.kind:9s} {event.message}", file=out)
    if ended is not None:
        print(f"sitl: error: {ended}; rows up to it are kept", file=sys.stderr)
        return EXIT_DEPARTED
    if request.csv_path is None:
        _summary(request, sim, start, start_outputs, out)
    return 0


def _summary(
    request: SimulateRequest,
    sim: Simulation,
    start: State,
    start_outputs: np.ndarray,
    out: IO[str],
) -> None:
    """A short table: where the run started and ended."""
    end, o = sim.state, sim.outputs()
    table = Table(
        title=f"{request.aircraft.name}: {sim.time_s:.1f} s, "
        f"{request.config.integrator} dt {request.config.dt_s:g} s"
    )
    table.add_column("quantity")
    table.add_column("start", justify="right")
    table.add_column("end", justify="right")
    rows = [
        ("altitude [m]", start.alt_m, end.alt_m),
        ("airspeed [m/s]", start_outputs[O_AIRSPEED], o[O_AIRSPEED]),
        ("roll [deg]", math.degrees(start_outputs[O_ROLL]), math.degrees(o[O_ROLL])),
        ("pitch [deg]", math.degrees(start_outputs[O_PITCH]), math.degrees(o[O_PITCH])),
        ("heading [deg]", math.degrees(start_outputs[O_HEADING]), math.degrees(o[O_HEADING])),
        ("alpha [deg]", math.degrees(start_outputs[O_ALPHA]), math.degrees(o[O_ALPHA])),
        ("latitude [deg]", math.degrees(start.lat_rad), math.degrees(end.lat_rad)),
        ("longitude [deg]", math.degrees(start.lon_rad), math.degrees(end.lon_rad)),
        ("north [m]", 0.0, end.north_m),
        ("east [m]", 0.0, end.east_m),
    ]
    for name, a, b in rows:
        table.add_row(escape(name), f"{a:.4f}", f"{b:.4f}")
    c = sim.controls
    Console(file=out, width=100).print(table)
    print(
        f"controls: aileron {c.aileron:+.4f}  elevator {c.elevator:+.4f}  "
        f"rudder {c.rudder:+.4f}  throttle {c.throttle:.4f}",
        file=out,
    )


def describe_aircraft(profile: AircraftProfile, out: IO[str] | None = None) -> None:
    """Print a profile: every value in SI with its source."""
    table = Table(title=f"{profile.name}: {profile.description}")
    table.add_column("field")
    table.add_column("value (SI)", justify="right")
    table.add_column("source")
    sections = ("geometry", "mass", "aerodynamics", "stall", "damping", "controls")
    for section in (*sections, "propulsion", "gear"):
        for name, value in getattr(profile, section).rows():
            key = f"{section}.{name}"
            table.add_row(key, f"{value:.6g}", profile.sources.get(key, "default"))
    console = Console(file=out or sys.stdout, width=120)
    console.print(table)
    for key, citation in profile.references.items():
        console.print(f"{escape(key)}: {escape(citation)}")
