"""``sitl fly``: the world flown by the built-in autopilot, PX4 or ArduPilot (the CLI half).

    sitl fly [--mission FILE] [--aircraft c172] [--autopilot builtin|px4|ardupilot]
             [--speed 1|N|max]
             [--duration S] [--seed N] [--wind SPEED@FROM_DEG]
             [--turbulence light|moderate|severe] [--fail NAME[=VALUE]@T ...]
             [--sensor-config FILE]
             [--record FILE.tlog] [--summary FILE.json] [--truth] [--progress]
             [--gcs URL ...] [--sdk URL ...] [--no-mavlink] [--sysid N]
             [--identity ardupilot|generic|px4] [--air-start | --runway]
             [--lat DEG --lon DEG --heading DEG --field-elevation M] [--mqtt URL ...]
             [--bind HOST] [--max-peers N] [--web [HOST:]PORT [--web-controls]]
             [--flightgear [HOST:]PORT]
    PX4 only: [--instance N | --port P] [--device /dev/ttyX[:BAUD]] [--lockstep-timeout S]
             [--px4 BUILD_DIR [--mission FILE] [--summary FILE.json]]
    ArduPilot: [--instance N | --port P] [--ardupilot BINARY [--mission FILE] [--summary F]]

The runners are bridge.run.builtin (built-in autopilot), bridge.px4.run (PX4) and
bridge.ardupilot.run (ArduPilot); the launchers bridge.px4.launch and
bridge.ardupilot.launch start the autopilot itself;
exit status as bridge.run.summary documents (2: bad arguments or a bad mission file).
"""

import argparse
import math
from typing import Any

from bridge.cli.arguments import positive_int
from bridge.mavlink.link_policy import DEFAULT_MAX_PEERS, LOOPBACK, PEER_TIMEOUT_S
from sitl.environment.wind import SteadyWind, parse_wind
from sitl.sim.faults import ScheduledFault

IDENTITIES = ("ardupilot", "generic", "px4")
DEFAULT_IDENTITY = "ardupilot"  # what QGC, MAVProxy and MAVSDK all fly (README)
DEFAULT_SYSID = 1
MAX_SYSID = 255  # uint8, 0 is the broadcast id
# Options the PX4 runner does not take (PX4 flies its own mission and link).
BUILTIN_ONLY = (
    "mission",
    "wind",
    "turbulence",
    "fail",
    "summary",
    "sensor_config",
    "truth",
    "progress",
    "gcs",
    "sdk",
    "no_mavlink",
    "runway",
    "mqtt",
    "max_peers",
    "web_controls",
)
EXIT_STATUS_HELP = (
    "exit status (built-in autopilot): 0 mission completed (or, without a mission, "
    "stopped by Ctrl-C / SIGTERM or --duration), 1 crash, 2 bad arguments or mission "
    "file, 3 timeout (--duration before the end), 4 failsafe, 5 mission ended with items "
    "not reached, 130 interrupted during a mission"
)
# Options only PX4's runner takes, with their defaults.
PX4_ONLY = {"instance": 0, "port": None, "device": None, "lockstep_timeout": 0.010}
# ArduPilot's JSON link: UDP, ArduPilot blocks on each answer (no lockstep timeout, no serial).
ARDUPILOT_REFUSES = ("device", "lockstep_timeout")
ARDUPILOT_DEFAULTS = {"instance": 0}
# What a launched autopilot's main job takes besides the link's options.
LAUNCH_TAKES = ("mission", "summary", "progress")


def _wind(text: str) -> SteadyWind:
    """SPEED@FROM_DEG -> SteadyWind (argparse type)."""
    try:
        return parse_wind(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def _fault(text: str) -> ScheduledFault:
    """NAME[=VALUE]@T -> ScheduledFault (argparse type)."""
    try:
        return ScheduledFault.parse(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def _sysid(text: str) -> int:
    """1..255 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 1 <= value <= MAX_SYSID:
        raise argparse.ArgumentTypeError(f"must be within 1..{MAX_SYSID}, got {value}")
    return value


def register(commands: Any) -> None:
    """Add ``sitl fly`` to the ``sitl`` subcommands (argparse subparsers)."""
    fly = commands.add_parser(
        "fly",
        help="fly a mission, or serve ground stations, with the built-in autopilot or PX4",
        epilog=EXIT_STATUS_HELP,
    )
    fly.add_argument("--autopilot", choices=("builtin", "px4", "ardupilot"), default="builtin")
    fly.add_argument("--mission", metavar="FILE", help="QGC .plan or WPL 110 file to fly")
    fly.add_argument("--aircraft", default="c172", help="profile name (sitl aircraft list)")
    fly.add_argument("--speed", help="1 (real time, builtin default), N (N x) or max")
    fly.add_argument(
        "--duration",
        type=float,
        help="simulated seconds (default 3600 with a mission, else until Ctrl-C)",
    )
    fly.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    fly.add_argument(
        "--wind", type=_wind, metavar="SPEED@FROM_DEG", help="steady wind [m/s, deg], e.g. 5@270"
    )
    fly.add_argument("--turbulence", choices=("light", "moderate", "severe"))
    fly.add_argument(
        "--fail",
        type=_fault,
        action="append",
        default=[],
        metavar="NAME[=VALUE]@T",
        help="inject a failure at simulated time T [s] (sitl.sim.faults)",
    )
    fly.add_argument(
        "--sensor-config", metavar="FILE", help="sensor rates and errors (TOML or JSON)"
    )
    fly.add_argument("--record", metavar="FILE.tlog", help="record every MAVLink message + truth")
    fly.add_argument("--summary", metavar="FILE.json", help="write the summary as JSON")
    fly.add_argument(
        "--truth", action="store_true", help="the autopilot flies on ground truth (no estimator)"
    )
    fly.add_argument(
        "--progress", action="store_true", help="live progress line even without a terminal"
    )
    fly.add_argument(
        "--gcs",
        action="append",
        metavar="URL",
        help="ground station link, repeatable (default udpout:127.0.0.1:14550; none: no default)",
    )
    fly.add_argument(
        "--sdk",
        action="append",
        metavar="URL",
        help="SDK link, repeatable (default udpout:127.0.0.1:14540; none: no default)",
    )
    fly.add_argument("--no-mavlink", action="store_true", help="no ground-station or SDK link")
    fly.add_argument("--sysid", type=_sysid, default=DEFAULT_SYSID, help="MAVLink system id")
    fly.add_argument("--identity", choices=IDENTITIES, default=DEFAULT_IDENTITY)
    fly.add_argument(
        "--signing-key",
        metavar="FILE",
        help="MAVLink 2 signing: a file with 64 hex digits or a passphrase (its timestamp is"
        " kept in FILE.timestamp); only signed frames are obeyed",
    )
    start = fly.add_mutually_exclusive_group()
    start.add_argument("--air-start", action="store_true", help="start in trimmed flight")
    start.add_argument("--runway", action="store_true", help="start at rest on the runway")
    fly.add_argument("--lat", type=float, help="home latitude [deg] (default KAEG)")
    fly.add_argument("--lon", type=float, help="home longitude [deg]")
    fly.add_argument("--heading", type=float, help="start heading [deg true]")
    fly.add_argument("--field-elevation", type=float, help="home elevation [m MSL]")
    fly.add_argument(
        "--bind",
        default=LOOPBACK,
        help="local address of udpin:PORT and tcpin:PORT (and PX4's link), and the one a"
        " udpout beyond loopback sends from; anything but loopback exposes the vehicle"
        " (README: Security)",
    )
    fly.add_argument(
        "--max-peers",
        type=positive_int,
        metavar="N",
        help=f"peers that may join each link by talking (default {DEFAULT_MAX_PEERS}); silent"
        f" ones are forgotten after {PEER_TIMEOUT_S:g} s",
    )
    try:
        from bridge.mqtt.service import add_mqtt_arguments
    except ModuleNotFoundError as error:
        if error.name != "bridge.mqtt.service":
            raise
    else:
        add_mqtt_arguments(fly)
    from bridge.web.options import add_flightgear_arguments, add_web_arguments

    add_web_arguments(fly)
    add_flightgear_arguments(fly)
    px4 = fly.add_argument_group("PX4 and ArduPilot")
    px4.add_argument(
        "--instance", type=int, help="autopilot instance N: PX4 TCP 4560+N, ArduPilot UDP 9002+10N"
    )
    px4.add_argument(
        "--port", type=int, help="TCP (PX4) or UDP (ArduPilot) port (overrides --instance; 0: any)"
    )
    px4.add_argument(
        "--device", metavar="/dev/ttyX[:BAUD]", help="HITL over a serial port instead of TCP"
    )
    px4.add_argument("--lockstep-timeout", type=float, help="wait for PX4's answer [s]")
    px4.add_argument(
        "--px4",
        metavar="BUILD_DIR",
        help="start PX4 SITL from this build folder (with --mission: fly the mission on it)",
    )
    px4.add_argument(
        "--ardupilot",
        metavar="ARDUPLANE_BINARY",
        help="start this ArduPlane SITL binary (with --mission: fly the mission on it)",
    )
    fly.set_defaults(run=run)


def _given(args: argparse.Namespace, name: str) -> bool:
    value = getattr(args, name, None)
    return value not in (None, False, [], ())


def _run_ardupilot(args: argparse.Namespace) -> int:
    """``--autopilot ardupilot``: ArduPilot's JSON link (bridge.ardupilot.run), or launched."""
    launched = getattr(args, "ardupilot", None) is not None
    taken = LAUNCH_TAKES if launched else ()
    wrong = [n for n in BUILTIN_ONLY if n not in taken and _given(args, n)]
    if not launched and _given(args, "mission"):
        raise ValueError("--mission with --autopilot ardupilot needs --ardupilot ARDUPLANE_BINARY")
    wrong += [n for n in (*ARDUPILOT_REFUSES, "px4") if _given(args, n)]
    if wrong:
        names = ", ".join("--" + n.replace("_", "-") for n in wrong)
        raise ValueError(f"{names}: not with --autopilot ardupilot")
    for name, default in ARDUPILOT_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    if launched:
        from bridge.ardupilot.launch import launch_from_args

        return launch_from_args(args)
    from bridge.ardupilot.run import fly_from_args  # lazily

    return fly_from_args(args)


def run(args: argparse.Namespace) -> int:
    """Run ``sitl fly`` from its parsed arguments; ValueError names a bad one."""
    if args.autopilot == "ardupilot":
        return _run_ardupilot(args)
    if args.autopilot == "px4":
        launched = getattr(args, "px4", None) is not None
        if not launched and _given(args, "mission"):
            raise ValueError("--mission with --autopilot px4 needs --px4 BUILD_DIR")
        if _given(args, "ardupilot"):
            raise ValueError("--ardupilot: --autopilot ardupilot only")
        taken = LAUNCH_TAKES if launched else ()
        wrong = [n for n in BUILTIN_ONLY if n not in taken and _given(args, n)]
        if wrong:
            names = ", ".join("--" + n.replace("_", "-") for n in wrong)
            raise ValueError(f"{names}: built-in autopilot only (not with --autopilot px4)")
        for name, default in PX4_ONLY.items():
            if getattr(args, name) is None:
                setattr(args, name, default)
        if launched:
            from bridge.px4.launch import launch_from_args

            return launch_from_args(args)
        from bridge.px4.run import fly_from_args  # lazily: pymavlink only for fly

        return fly_from_args(args)
    wrong = [n for n in PX4_ONLY if getattr(args, n) is not None]
    wrong += [n for n in ("ardupilot", "px4") if getattr(args, n, None) is not None]
    if wrong:
        names = ", ".join("--" + n.replace("_", "-") for n in wrong)
        raise ValueError(f"{names}: --autopilot px4 or ardupilot only")
    if args.heading is not None and not math.isfinite(args.heading):
        raise ValueError("--heading must be a finite number")
    from bridge.run.builtin import fly_from_args as fly_builtin

    return fly_builtin(args)
