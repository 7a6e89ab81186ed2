"""``sitl fly``: the world flown by the built-in autopilot or by PX4 (the CLI half)."""

import argparse
from typing import Any


def register(commands: Any) -> None:
    """Add ``sitl fly`` to the ``sitl`` subcommands (argparse subparsers)."""
    fly = commands.add_parser("fly", help="fly with an external autopilot (PX4 SITL link)")
    fly.add_argument("--autopilot", choices=("px4",), required=True)
    fly.add_argument("--aircraft", default="c172", help="profile name (sitl aircraft list)")
    fly.add_argument("--instance", type=int, default=0, help="PX4 instance N: TCP port 4560+N")
    fly.add_argument("--port", type=int, help="TCP port (overrides --instance; 0: any free one)")
    fly.add_argument("--bind", default="127.0.0.1", help="address to listen on")
    fly.add_argument(
        "--device", metavar="/dev/ttyX[:BAUD]", help="HITL over a serial port instead of TCP"
    )
    fly.add_argument("--air-start", action="store_true", help="start in trimmed flight")
    fly.add_argument("--speed", help="1 (real time), N (N x) or max (default PX4_SIM_SPEED_FACTOR)")
    fly.add_argument("--duration", type=float, help="simulated seconds (default: until PX4 leaves)")
    fly.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    fly.add_argument("--lat", type=float, help="home latitude [deg] (default KAEG)")
    fly.add_argument("--lon", type=float, help="home longitude [deg]")
    fly.add_argument("--heading", type=float, help="runway heading [deg]")
    fly.add_argument("--field-elevation", type=float, help="home elevation [m MSL]")
    fly.add_argument(
        "--lockstep-timeout", type=float, default=0.010, help="wait for PX4's answer [s]"
    )

    fly.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``sitl fly`` from its parsed arguments; ValueError names a bad one."""
    from bridge.px4_run import fly_from_args  # lazily: pymavlink only for fly

    return fly_from_args(args)
