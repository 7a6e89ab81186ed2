"""What the AOT build runs under numba's JIT to learn every kernel's signatures.

numba compiles a kernel for each combination of argument types it is called with
(``dispatcher.signatures``); the AOT module exports exactly those. The workload
flies what the simulator flies, through its public entry points: the built-in
autopilot on its sensors (turbulence, steady wind, gusts, sensor and GPS faults) in
the air and from rest on a runway (ground contact), on ground truth, the open-loop
``sitl simulate`` runs (Euler and RK4, book and WGS-84 navigators, sea-level and
ISA air, trims, a runway take-off with a sensor log), and the steady-flight
figures. Each part runs on its own: one that fails (an API changed under it) is
reported and the rest still run; a kernel no part reached gets no export and runs
as plain Python in AOT mode (sitl.compile.jit).
"""

import argparse
import contextlib
import io
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

# The main job's mission (missions/book-scenario.waypoints), embedded: the build
# also runs from an installed package, without the repository's missions/.
BOOK_SCENARIO_WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t35.0844\t-106.6504\t1632\t1
1\t0\t3\t16\t0\t0\t0\t0\t35.1150622\t-106.6504\t1000\t1
2\t0\t3\t16\t0\t0\t0\t0\t35.0938751\t-106.6149237\t1000\t1
3\t0\t3\t16\t0\t0\t0\t0\t35.0595938\t-106.6284744\t1000\t1
4\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""
# KAEG runway 04 (missions/kaeg-runway-circuit.waypoints): take-off, one waypoint, land.
RUNWAY_WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t35.137417\t-106.8032509\t1779\t1
1\t0\t3\t22\t10\t0\t0\t0\t35.1529831\t-106.7873506\t150\t1
2\t0\t3\t16\t0\t0\t0\t0\t35.1650286\t-106.7750463\t300\t1
3\t0\t3\t21\t0\t0\t0\t0\t35.1394879\t-106.8011356\t0\t1
"""
RUNWAY_HEADING_DEG = 40.0  # KAEG runway 04, true
AIR_FLIGHT_S = 12.0  # simulated [s]: past the estimator's settling, a GPS loss and return
RUNWAY_FLIGHT_S = 12.0  # the take-off roll, brakes released, wheels on the ground
SEED = 1


@dataclass(frozen=True)
class Part:
    """One piece of the workload: a name for the build's log and what it runs."""

    name: str
    run: Callable[[Path], None]


def _air_start_mission(directory: Path, use_truth: bool, **world: object) -> None:
    """The book scenario's first legs from a trimmed air start (as benchmarks/bench_mission.py)."""
    from sitl.autopilot.flight.loop import fly_mission
    from sitl.autopilot.flight.start import trimmed_air_start
    from sitl.autopilot.mission.files import load_mission
    from sitl.autopilot.params import params_for
    from sitl.profile.aircraft import load_aircraft

    path = directory / "book.waypoints"
    path.write_text(BOOK_SCENARIO_WPL)
    mission = load_mission(path)
    home = mission.local_frame()
    aircraft = load_aircraft("c172")
    config, controls = trimmed_air_start(
        mission.items, home, aircraft, params_for(aircraft.name), seed=SEED, **world
    )
    fly_mission(
        config,
        mission.items,
        use_truth=use_truth,
        duration_s=AIR_FLIGHT_S,
        home=home,
        initial_controls=controls,
    )


def air_on_sensors(directory: Path) -> None:
    """On the sensors in light turbulence and wind, with GPS and sensor faults."""
    from sitl.environment.wind import SteadyWind
    from sitl.sim.faults import ScheduledFault

    faults = tuple(
        ScheduledFault.parse(text)
        for text in (
            "gps-loss@3",
            "gps-restore@5",
            "baro-bias=20@4",
            "gyro-noise=2@4",
            "mag-stuck@5",
            "accel-restore@6",
            "airspeed-bias=1@6",
            "wind=8/270@7",
            "engine@9",
            "engine-restore@10",
        )
    )
    _air_start_mission(
        directory,
        use_truth=False,
        turbulence="light",
        steady_wind=SteadyWind(5.0, 300.0),
        faults=faults,
    )


def air_on_truth(directory: Path) -> None:
    """On ground truth, calm air (the default main job's other path)."""
    _air_start_mission(directory, use_truth=True)


def runway_take_off(directory: Path) -> None:
    """From rest on KAEG's runway on the sensors: ground contact, brakes, steering."""
    from sitl.autopilot.flight.loop import FlightLoop
    from sitl.autopilot.mission.files import load_mission
    from sitl.environment.conditions import Environment
    from sitl.geodesy import LocalFrame
    from sitl.model.state import Controls
    from sitl.profile.aircraft import load_aircraft
    from sitl.sim.resting import resting_state
    from sitl.sim.trim import steady_engine
    from sitl.sim.world import WorldConfig

    path = directory / "runway.waypoints"
    path.write_text(RUNWAY_WPL)
    mission = load_mission(path)
    assert mission.home is not None
    home = LocalFrame(*mission.home)
    aircraft = load_aircraft("c172")
    environment = Environment(ground_alt_m=home.alt_msl_m)
    rest = resting_state(aircraft, environment, home.lat_deg, home.lon_deg, RUNWAY_HEADING_DEG)
    start = steady_engine(aircraft, environment, rest, Controls())
    loop = FlightLoop(
        WorldConfig(
            aircraft=aircraft, environment=environment, start=start, seed=SEED, turbulence="light"
        ),
        mission.items,
        home=home,
        initial_controls=Controls(brake=1.0),
    )
    while loop.time_s < RUNWAY_FLIGHT_S and loop.step():
        pass


def _simulate(**arguments: object) -> None:
    """One ``sitl simulate`` run in this process, its options named as the CLI's.

    Built as the CLI builds it (``SimulateRequest.from_args``) without bridge.cli.main,
    whose parser imports the bridge's commands (pymavlink, aiomqtt): the build
    environment of ``pip install`` has only what [build-system] requires.
    """
    from sitl.sim.openloop import SimulateRequest, simulate

    options: dict[str, object] = {
        "dt": None,
        "integrator": "rk4",
        "no_damping": False,
        "airspeed": 44.0,
        "altitude": 1000.0,
        "lat": 35.0844,
        "lon": -106.6504,
        "heading": 0.0,
        "atmosphere": "isa",
        "navigator": "wgs84",
        "trim": False,
        "input": [],
        "csv": None,
        "wind": None,
        "turbulence": None,
        "runway": False,
        "field_elevation": None,
        "sensors": None,
        "sensor_config": None,
        "fail": [],
        "seed": SEED,
    }
    options.update(arguments)
    request = SimulateRequest.from_args(argparse.Namespace(**options))
    status = simulate(request, out=io.StringIO())
    if status != 0:
        raise RuntimeError(f"sitl simulate {arguments}: exit status {status}")


def simulate_book(directory: Path) -> None:
    """The book's model: Euler at 0.1 s, sea-level air, the book's sphere, trimmed."""
    from sitl.sim.openloop import ControlInput

    _simulate(
        aircraft="book-c172",
        duration=3.0,
        integrator="euler",
        atmosphere="sea-level",
        navigator="book",
        trim=True,
        no_damping=True,
        input=[ControlInput.parse("rudder=0.2@1")],
        csv=str(directory / "book.csv"),
    )


def simulate_c172(directory: Path) -> None:
    """The c172 open loop: trimmed RK4 in wind and turbulence, then a runway take-off."""
    from sitl.environment.wind import parse_wind
    from sitl.sim.faults import ScheduledFault
    from sitl.sim.openloop import ControlInput

    _simulate(
        aircraft="c172",
        duration=3.0,
        trim=True,
        wind=parse_wind("5@40"),
        turbulence="moderate",
        input=[ControlInput.parse("elevator=0.1@1")],
        fail=[ScheduledFault.parse("engine@2")],
        csv=str(directory / "c172.csv"),
        sensors=str(directory / "c172-sensors.csv"),
    )
    _simulate(
        aircraft="c172",
        duration=6.0,
        runway=True,
        altitude=1779.0,
        lat=35.1452,
        lon=-106.7953,
        heading=40.0,
        wind=parse_wind("5@40"),
        turbulence="light",
        input=[ControlInput.parse("throttle=1@1"), ControlInput.parse("elevator=0.3@2")],
        fail=[ScheduledFault.parse("gps-loss@3")],
        csv=str(directory / "runway.csv"),
        sensors=str(directory / "runway-sensors.csv"),
    )


def performance_figures(_directory: Path) -> None:
    """Stall, maximum level speed and climb of both profiles (sitl.sim.performance)."""
    from sitl.environment.conditions import Environment
    from sitl.profile.aircraft import load_aircraft
    from sitl.sim import performance
    from sitl.sim.trim import TrimError

    for name in ("c172", "book-c172"):
        aircraft = load_aircraft(name)
        environment = Environment()
        figures = (
            (performance.stall, (1000.0,)),
            (performance.max_level_speed, (1000.0,)),
            (performance.climb, (1000.0, 38.6)),
        )
        for figure, arguments in figures:
            # the book's model has no such steady flight: its kernels still ran
            with contextlib.suppress(TrimError, ValueError):
                figure(aircraft, environment, *arguments)


def library_calls(_directory: Path) -> None:
    """Kernels the flights may not call: batched steps, the truth vector, noise paths.

    One call each, each on its own (a kernel renamed or gone is skipped).
    """
    import numpy as np

    from sitl.environment.conditions import Environment
    from sitl.environment.turbulence import DrydenTurbulence
    from sitl.model import integrators, truth
    from sitl.model.state import Controls, State
    from sitl.profile.aircraft import load_aircraft
    from sitl.sensors import noise
    from sitl.sim import simulation

    aircraft = load_aircraft("c172")
    environment = Environment()
    start = State.level(airspeed_mps=50.0, alt_m=1000.0, lat_deg=35.0, lon_deg=-106.6)
    sim = simulation.Simulation(aircraft, environment, start, simulation.SimulationConfig())
    x = np.ascontiguousarray(sim.state_array, dtype=np.float64)
    u = np.ascontiguousarray(Controls(throttle=0.7).to_array(), dtype=np.float64)
    a, e = aircraft.pack(), environment.pack()
    rk4, dt = integrators.INTEGRATOR_RK4, simulation.SITL_DT_S
    calls: tuple[Callable[[], object], ...] = (
        lambda: simulation.advance_many(rk4, x, u, a, e, dt, 2),
        lambda: truth.truth_fields(x, u, a, e),
        lambda: DrydenTurbulence("light", SEED, dt).sample(3, 300.0, 50.0),
        lambda: noise.gauss_markov_path(np.zeros(3), 0.99, np.ones((4, 3))),
    )
    for call in calls:
        with contextlib.suppress(AttributeError, ImportError, TypeError):
            call()


PARTS = (
    Part("mission on sensors, turbulence, faults", air_on_sensors),
    Part("mission on truth", air_on_truth),
    Part("runway take-off on sensors", runway_take_off),
    Part("sitl simulate book-c172", simulate_book),
    Part("sitl simulate c172 (air, runway)", simulate_c172),
    Part("performance figures", performance_figures),
    Part("kernels called directly", library_calls),
)


def run_all(report: Callable[[str, BaseException | None], None]) -> None:
    """Run every part in a temporary directory; ``report(name, error or None)`` after each."""
    with tempfile.TemporaryDirectory(prefix="sitl-aot-workload-") as name:
        for part in PARTS:
            try:
                part.run(Path(name))
            except Exception as error:  # a part that breaks must not stop the build
                report(part.name, error)
            else:
                report(part.name, None)
