"""The pictures of a run for a runner without a FlightLoop: --web and --flightgear.

The PX4 runner (bridge/px4/run.py; ArduPilot's likewise) steps a World and knows what
its autopilot says over its link (armed, a mode name). ``RunViews.from_args`` opens
the page (bridge.web: a WebServer and its WebFeed) and the FlightGear output
(bridge.flightgear) that the arguments ask for; ``after_step(world, controls, ...)``
after every physics step feeds each when it is due (wall clock, a clock read when it
is not); ``close()`` stops them. The built-in runner has Services for both instead
(bridge/run/builtin.py: view_services).
"""

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from sitl.geodesy import LocalFrame
from sitl.model.state import Controls

if TYPE_CHECKING:
    from bridge.flightgear.output import FlightGearOutput
    from bridge.web.service import WebFeed
    from sitl.profile.aircraft import AircraftProfile
    from sitl.sim.world import World


class RunViews:
    """The page and FlightGear of one run (module docstring)."""

    def __init__(self, web: "WebFeed | None", flightgear: "FlightGearOutput | None") -> None:
        """Feed these (either may be None)."""
        self.web = web
        self.flightgear = flightgear

    @classmethod
    def from_args(
        cls,
        args: argparse.Namespace,
        *,
        home: LocalFrame,
        aircraft: "AircraftProfile",
        heading_rad: float,
        loiter_radius_m: float,
        source: str,
        say: Callable[[str], object],
    ) -> "RunViews | None":
        """The views ``--web`` and ``--flightgear`` ask for (None: neither); ValueError if bad."""
        from bridge.web.options import flightgear_address, web_options

        web_opts = web_options(args)
        fg = flightgear_address(args)
        if web_opts is None and fg is None:
            return None
        feed = output = None
        if web_opts is not None:
            from bridge.web.server import WebServer
            from bridge.web.service import WebFeed, hello

            server = WebServer(web_opts.host, web_opts.port, hello=hello(modes=())).start()
            feed = WebFeed(
                server,
                home,
                aircraft,
                runway_heading_rad=heading_rad,
                loiter_radius_m=loiter_radius_m,
                source=source,
            )
            say(f"sitl: web page at {server.url}")
        if fg is not None:
            from bridge.flightgear.output import FlightGearOutput

            output = FlightGearOutput(*fg)
            say(f"sitl: FlightGear native FDM to {fg[0]}:{fg[1]} (udp)")
        return cls(feed, output)

    def after_step(self, world: "World", controls: Controls, autopilot: dict[str, Any]) -> None:
        """Feed what is due: the page (with ``autopilot``'s keys: mode, armed) and FlightGear."""
        if self.web is not None and self.web.due():
            self.web.world(world, controls, autopilot)
        if self.flightgear is not None and self.flightgear.due():
            self.flightgear.send_world(world, controls)

    def close(self) -> None:
        """Stop the page's server and close FlightGear's socket."""
        if self.web is not None:
            self.web.server.close()
        if self.flightgear is not None:
            self.flightgear.close()


class ViewsRequest(Protocol):
    """What a link runner's request holds that its views need (PX4's, ArduPilot's)."""

    @property
    def views_args(self) -> argparse.Namespace | None:
        """``--web`` and ``--flightgear`` as parsed; None: neither."""

    @property
    def aircraft(self) -> "AircraftProfile":
        """The profile flown."""

    @property
    def lat_deg(self) -> float:
        """Home's latitude [deg]."""

    @property
    def lon_deg(self) -> float:
        """Home's longitude [deg]."""

    @property
    def field_elevation_m(self) -> float:
        """Home's elevation [m above MSL]."""

    @property
    def heading_deg(self) -> float:
        """The runway's (or the air start's) heading [deg from north]."""


def views_of(
    request: ViewsRequest, *, loiter_radius_m: float, source: str, say: Callable[[str], object]
) -> RunViews | None:
    """The page and FlightGear output a link runner's request asks for (None: neither)."""
    if request.views_args is None:
        return None
    return RunViews.from_args(
        request.views_args,
        home=LocalFrame(request.lat_deg, request.lon_deg, request.field_elevation_m),
        aircraft=request.aircraft,
        heading_rad=math.radians(request.heading_deg),
        loiter_radius_m=loiter_radius_m,
        source=source,
        say=say,
    )
