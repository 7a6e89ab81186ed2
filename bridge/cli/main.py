"""The ``sitl`` command line: scripts and other tools drive it, so it stays stable.

    sitl simulate --aircraft NAME --duration S [--dt S] [--integrator euler|rk4]
                  [--no-damping] [--airspeed MPS] [--altitude M] [--lat DEG --lon DEG]
                  [--heading DEG] [--atmosphere isa|sea-level] [--navigator book|wgs84]
                  [--trim] [--input NAME=VALUE[@T] ...] [--csv FILE]
                  [--wind SPEED@FROM_DEG] [--turbulence light|moderate|severe]
                  [--runway] [--field-elevation M] [--sensors FILE] [--sensor-config FILE]
                  [--fail NAME[=VALUE]@T ...] [--seed N]
    sitl fly [--autopilot builtin] [--mission FILE] [--aircraft NAME] [--speed 1|N|max]
             [--duration S] [--seed N] [--wind SPEED@FROM_DEG] [--turbulence LEVEL]
             [--fail NAME[=VALUE]@T ...] [--record FILE.tlog] [--summary FILE.json]
             [--truth] [--gcs URL ...] [--sdk URL ...] [--no-mavlink] [--sysid N]
             [--identity ardupilot|generic|px4] [--air-start | --runway] [--mqtt URL ...]
    sitl fly --autopilot px4 [--aircraft NAME] [--instance N] [--port P] [--bind HOST]
             [--device /dev/ttyX[:BAUD]] [--air-start] [--speed 1|N|max] [--record FILE]
             [--duration S] [--seed N] [--lockstep-timeout S]
             [--lat DEG --lon DEG --heading DEG --field-elevation M]
    sitl autopilot --connect tcp:HOST:PORT [--mission FILE] [--truth] [--summary FILE]
    sitl replay FILE.tlog --check [--tolerance-m M] | --gcs URL [--speed N|max]
    sitl report FILE.tlog -o DIR
    sitl batch SUITE.toml [--workers N] [--ray [ADDRESS]] [--out DIR] [--junit FILE]
               [--filter TEXT] [--fail-fast] [--resume DIR]
    sitl aircraft list
    sitl aircraft show NAME

Bad arguments or an unknown aircraft: a one-line error on stderr and exit status 2.
"""

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from sitl.environment.wind import SteadyWind, parse_wind
from sitl.profile.aircraft import AircraftProfileError, list_aircraft, load_aircraft
from sitl.sim.faults import ScheduledFault
from sitl.sim.openloop import ControlInput, SimulateRequest, describe_aircraft, simulate
from sitl.sim.resting import RestingStateError
from sitl.sim.trim import TrimError

# Commands that live at the edges (bridge/): each module has register(commands),
# which adds its subparser with set_defaults(run=function(args) -> exit status).
EXTENSIONS = (
    "bridge.cli.fly",  # sitl fly: built-in autopilot or PX4
    "bridge.cli.autopilot",  # sitl autopilot --connect: the built-in autopilot as PX4
    "bridge.cli.replay",  # sitl replay FILE.tlog --check | --gcs URL
    "bridge.cli.report",  # sitl report FILE.tlog -o DIR
    "bridge.cli.batch",  # sitl batch SUITE.toml: scenario suites, local pool or Ray
)

EXIT_USAGE = 2
EXIT_DEPARTED = 1

# The book's scenario flies over the New Mexico high desert near Albuquerque:
# default start at Albuquerque International Sunport (KABQ), WGS-84 degrees.
DEFAULT_LAT_DEG = 35.0402
DEFAULT_LON_DEG = -106.6090


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line and exit with status 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``sitl: error: message`` and exit 2 (no usage block)."""
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _parse_input(text: str) -> ControlInput:
    """NAME=VALUE[@T] -> ControlInput (argparse type)."""
    try:
        return ControlInput.parse(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def _parse_wind(text: str) -> SteadyWind:
    """SPEED@FROM_DEG -> SteadyWind (argparse type)."""
    try:
        return parse_wind(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def _parse_fault(text: str) -> ScheduledFault:
    """NAME[=VALUE]@T -> ScheduledFault (argparse type)."""
    try:
        return ScheduledFault.parse(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``sitl`` command."""
    parser = _Parser(prog="sitl", description="sitl-bridge: fixed-wing MAVLink SITL simulator")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = commands.add_parser("simulate", help="fly the physics open loop and report it")
    sim.add_argument("--aircraft", required=True, help="profile name (sitl aircraft list)")
    sim.add_argument("--duration", type=float, required=True, help="simulated seconds")
    sim.add_argument("--dt", type=float, help="step [s] (default 0.1 euler, 0.004 rk4)")
    sim.add_argument("--integrator", choices=("euler", "rk4"), default="rk4")
    sim.add_argument("--no-damping", action="store_true", help="switch off rate damping")
    sim.add_argument("--airspeed", type=float, default=44.0, help="true airspeed [m/s]")
    sim.add_argument("--altitude", type=float, default=1000.0, help="altitude MSL [m]")
    sim.add_argument("--lat", type=float, default=DEFAULT_LAT_DEG, help="latitude [deg]")
    sim.add_argument("--lon", type=float, default=DEFAULT_LON_DEG, help="longitude [deg]")
    sim.add_argument("--heading", type=float, default=0.0, help="true heading [deg]")
    sim.add_argument("--atmosphere", choices=("isa", "sea-level"), default="isa")
    sim.add_argument("--navigator", choices=("book", "wgs84"), default="wgs84")
    sim.add_argument("--trim", action="store_true", help="start in trimmed level flight")
    sim.add_argument(
        "--input",
        type=_parse_input,
        action="append",
        default=[],
        metavar="NAME=VALUE[@T]",
        help="set aileron|elevator|rudder|throttle to VALUE from time T [s] on",
    )
    sim.add_argument("--csv", help="write one row per step to this file")
    sim.add_argument(
        "--wind", type=_parse_wind, metavar="SPEED@FROM_DEG", help="steady wind, e.g. 10@270"
    )
    sim.add_argument("--turbulence", choices=("light", "moderate", "severe"))
    sim.add_argument("--runway", action="store_true", help="start at rest on the runway")
    sim.add_argument(
        "--field-elevation",
        type=float,
        help="ground elevation [m MSL] (default: none in the air; --altitude with --runway)",
    )
    sim.add_argument("--sensors", metavar="FILE", help="write every sensor reading (CSV)")
    sim.add_argument(
        "--sensor-config",
        metavar="FILE",
        help="sensor rates and errors (TOML or JSON); needs --sensors",
    )
    sim.add_argument(
        "--fail",
        type=_parse_fault,
        action="append",
        default=[],
        metavar="NAME[=VALUE]@T",
        help="inject a failure at time T [s] (sitl.sim.faults)",
    )
    sim.add_argument("--seed", type=int, default=0, help="seed of every random draw")

    aircraft = commands.add_parser("aircraft", help="list or show aircraft profiles")
    which = aircraft.add_subparsers(dest="action", required=True, parser_class=_Parser)
    which.add_parser("list", help="the shipped profiles")
    show = which.add_parser("show", help="one profile with units and sources")
    show.add_argument("name")
    for module in EXTENSIONS:
        importlib.import_module(module).register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sitl`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "aircraft":
            if args.action == "list":
                for name in list_aircraft():
                    print(name)
                return 0
            describe_aircraft(load_aircraft(args.name))
            return 0
        if hasattr(args, "run"):  # a command of an extension module
            return args.run(args)
        request = SimulateRequest.from_args(args)
        return simulate(request)
    except (AircraftProfileError, TrimError, RestingStateError, ValueError) as error:
        print(f"sitl: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
