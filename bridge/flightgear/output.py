"""The FlightGear link: FGNetFDM packets (bridge.flightgear.fdm) over UDP at a wall rate.

``FlightGearOutput(host, port)`` sends from a non-blocking UDP socket (a full buffer or
no listener drops the packet, counted: the simulator never waits on FlightGear);
``due()`` says when the next packet is (``RATE_HZ`` of wall time, whatever the
simulation speed) and ``send_world(world, controls)`` sends the world's truth now.
Any runner can feed it so; ``FlightGearService`` is the built-in runner's Service.
Watch with ``fgfs --native-fdm=socket,in,60,,PORT,udp --fdm=null --aircraft=c172p``.
"""

import socket
import time
from typing import TYPE_CHECKING

from bridge.flightgear.fdm import FdmInput, pack
from bridge.run.pacer import WallTicker
from sitl.environment import atmosphere
from sitl.model.state import Controls

if TYPE_CHECKING:
    from sitl.autopilot.flight.loop import FlightLoop
    from sitl.sim.world import World

RATE_HZ = 60.0  # FlightGear's --native-fdm=socket,in,60: one packet per frame


class FlightGearOutput:
    """FGNetFDM packets to ``host:port`` (module docstring)."""

    def __init__(self, host: str, port: int, rate_hz: float = RATE_HZ) -> None:
        """Open the UDP socket (OSError names the address when it cannot)."""
        self.address = (host, port)
        self.ticker = WallTicker(rate_hz)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sent = 0
        self.dropped = 0

    def due(self) -> bool:
        """Time for a packet (wall clock)."""
        return self.ticker.due()

    def send_world(self, world: "World", controls: Controls) -> None:
        """Send the packet of ``world``'s truth now with the ``controls`` flown."""
        simulation = world.simulation
        truth = simulation.truth()
        ground = truth.ground_alt_msl_m
        packet = pack(
            FdmInput(
                lat_deg=truth.lat_deg,
                lon_deg=truth.lon_deg,
                alt_msl_m=truth.alt_msl_m,
                agl_m=truth.alt_msl_m - (ground if ground is not None else 0.0),
                quaternion=truth.quaternion,
                rates_body_radps=truth.angular_rate_body_radps,
                velocity_ned_mps=truth.velocity_ned_mps,
                wind_ned_mps=truth.wind_ned_mps,
                cas_mps=atmosphere.calibrated_airspeed_mps(truth.impact_pressure_pa),
                specific_force_body_mps2=truth.specific_force_body_mps2,
                aileron=controls.aileron,
                elevator=controls.elevator,
                rudder=controls.rudder,
                prop_speed_radps=simulation.state.prop_speed_radps,
                engine_running=not simulation.environment.engine_failed,
                unix_time_s=int(time.time()),
            )
        )
        try:
            self.sock.sendto(packet, self.address)
            self.sent += 1
        except OSError:  # (no buffer, nobody listening: a later packet follows)
            self.dropped += 1

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


class FlightGearService:
    """``--flightgear`` for the built-in runner (bridge/run/service.py)."""

    def __init__(self, output: FlightGearOutput) -> None:
        """Send through ``output``."""
        self.output = output

    def after_step(self, loop: "FlightLoop") -> None:
        """A packet when one is due."""
        if self.output.due():
            self.output.send_world(loop.world, loop.controls)

    def close(self) -> None:
        """Close the socket."""
        self.output.close()
