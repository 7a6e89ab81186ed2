"""The command line of ``--web`` and ``--flightgear`` (no aiohttp import: the CLI starts fast)."""

import argparse
import sys
from dataclasses import dataclass

from bridge.mavlink.url import is_loopback, resolve_ipv4
from bridge.run.address import parse_host_port


@dataclass(frozen=True)
class WebOptions:
    """Where the page is served and whether it may command the vehicle."""

    host: str
    port: int
    controls: bool = False


def add_web_arguments(parser: argparse.ArgumentParser, *, controls: bool = True) -> None:
    """Add --web [HOST:]PORT (and --web-controls when ``controls``)."""
    group = parser.add_argument_group("web page (bridge/web)")
    group.add_argument(
        "--web",
        metavar="[HOST:]PORT",
        help="serve the flight's page (2D, instruments, 3D) on HOST (default 127.0.0.1;"
        " another host exposes it) port PORT (0: any free one; the URL is printed)",
    )
    if controls:
        group.add_argument(
            "--web-controls",
            action="store_true",
            help="the page may command the vehicle (mode, faults, wind); off by default,"
            " refused with --signing-key (the page does not authenticate)",
        )


def web_options(args: argparse.Namespace) -> WebOptions | None:
    """The parsed --web options (None without --web); ValueError names a bad one."""
    controls = bool(getattr(args, "web_controls", False))
    if args.web is None:
        if controls:
            raise ValueError("--web-controls without --web [HOST:]PORT")
        return None
    if controls and getattr(args, "signing_key", None):
        raise ValueError(
            "--web-controls with --signing-key: the page does not authenticate, so it would"
            " command a vehicle that obeys only signed frames; leave one out"
        )
    host, port = parse_host_port(args.web, "--web")
    if not is_loopback(resolve_ipv4(host)):
        guard = "anyone who reaches it may command the vehicle" if controls else "read-only"
        print(
            f"sitl: warning: the web page on {host}:{port} is reachable beyond loopback ({guard})",
            file=sys.stderr,
            flush=True,
        )
    return WebOptions(host, port, controls)


def add_flightgear_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --flightgear [HOST:]PORT."""
    parser.add_argument(
        "--flightgear",
        metavar="[HOST:]PORT",
        help="send FlightGear native FDM packets (FGNetFDM v24, UDP) to HOST (default"
        " 127.0.0.1) port PORT: fgfs --native-fdm=socket,in,60,,PORT,udp --fdm=null",
    )


def flightgear_address(args: argparse.Namespace) -> tuple[str, int] | None:
    """The parsed --flightgear destination (None without it); ValueError names a bad one."""
    text = getattr(args, "flightgear", None)
    if text is None:
        return None
    host, port = parse_host_port(text, "--flightgear")
    if port == 0:
        raise ValueError("--flightgear needs a destination port (not 0)")
    return host, port
