"""A FlightLoop and a MavlinkVehicle in a background thread, paced at N x real time.

For the vehicle tests: ``VehicleHarness(...)`` builds the world (at rest on the
runway at KAEG, or trimmed in the air over it), the loop and the vehicle on an
ephemeral ``udpin:127.0.0.1:0`` port (``harness.port``), steps them in a thread at
``speed`` x real time, and ``stop()`` ends the thread and closes the vehicle. Also
a minimal pymavlink ground station (``Gcs``) that waits on conditions with timeouts.
"""

import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from bridge.mavlink.signing import SigningConfig
from bridge.run.pacer import Pacer
from bridge.vehicle.vehicle import MavlinkVehicle
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import params_for
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import SensorSuiteConfig
from sitl.sim.openloop import SimulateRequest, initial_condition
from sitl.sim.simulation import SITL_DT_S, SimulationConfig
from sitl.sim.world import WorldConfig

HOME = LocalFrame(35.1452, -106.7953, 1779.0)  # Double Eagle II (KAEG), runway 04
RUNWAY_HEADING_DEG = 40.0
AIR_START_HEIGHT_M = 300.0


def build_loop(
    runway: bool,
    mission: Sequence[MissionItem] = (),
    mode: Mode | None = None,
    seed: int = 0,
    sensors: bool = False,
) -> FlightLoop:
    """The c172 at KAEG: on the runway disarmed in MANUAL, or in the air armed in LOITER.

    ``sensors``: the autopilot flies on its estimator (slower); else on the truth.
    """
    aircraft = load_aircraft("c172")
    params = params_for("c172")
    environment = Environment(ground_alt_m=HOME.alt_msl_m)
    simulation = SimulationConfig(dt_s=SITL_DT_S, integrator="rk4")
    state, controls = initial_condition(
        SimulateRequest(
            aircraft=aircraft,
            duration_s=1.0,
            config=simulation,
            environment=environment,
            airspeed_mps=params.cruise_airspeed_mps,
            alt_m=HOME.alt_msl_m + (0.0 if runway else AIR_START_HEIGHT_M),
            lat_deg=HOME.lat_deg,
            lon_deg=HOME.lon_deg,
            heading_deg=RUNWAY_HEADING_DEG,
            trimmed=not runway,
            runway=runway,
        )
    )
    world = WorldConfig(
        aircraft=aircraft,
        environment=environment,
        start=state,
        simulation=simulation,
        sensors=SensorSuiteConfig() if sensors else None,
        seed=seed,
    )
    start_mode = mode if mode is not None else (Mode.MANUAL if runway else Mode.LOITER)
    loop = FlightLoop(
        world,
        mission,
        params,
        use_truth=not sensors,
        home=HOME,
        initial_controls=controls,
        mode=start_mode,
    )
    loop.autopilot.armed = not runway
    return loop


class VehicleHarness:
    """The loop and the vehicle stepped in a thread at ``speed`` x real time."""

    def __init__(
        self,
        *,
        runway: bool = False,
        mission: Sequence[MissionItem] = (),
        mode: Mode | None = None,
        speed: float = 4.0,
        identity: str = "ardupilot",
        endpoints: Sequence[str] = ("udpin:127.0.0.1:0",),
        sensors: bool = False,
        signing: SigningConfig | None = None,
    ) -> None:
        """Build and start; ``harness.port`` is the first endpoint's bound port."""
        self.loop = build_loop(runway, mission, mode, sensors=sensors)
        self.vehicle = MavlinkVehicle(list(endpoints), identity=identity, signing=signing)
        address = self.vehicle.endpoints[0].local_address
        assert address is not None
        self.port = address[1]
        self.speed = speed
        self.steps = 0
        self.error: BaseException | None = None
        self._stop = threading.Event()
        # the first step here: it may compile the physics (numba) for many seconds
        self.loop.step()
        self.vehicle.after_step(self.loop)
        self._thread = threading.Thread(target=self._run, name="vehicle-harness", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        loop, vehicle = self.loop, self.vehicle
        pacer = Pacer(self.speed)
        pacer.start(loop.time_s)
        try:
            while not self._stop.is_set():
                if not loop.step():
                    vehicle.after_step(loop)
                    time.sleep(0.01)
                    continue
                vehicle.after_step(loop)
                self.steps += 1
                pacer.wait(loop.time_s)
        except BaseException as exc:  # reported by stop()
            self.error = exc

    def stop(self) -> None:
        """End the thread, close the vehicle, raise what the thread raised."""
        self._stop.set()
        self._thread.join(timeout=10.0)
        self.vehicle.close()
        if self.error is not None:
            raise self.error

    def __enter__(self) -> "VehicleHarness":
        """The harness itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """``stop()``."""
        self.stop()


class Gcs:
    """A pymavlink ground station on udpout to the vehicle, heartbeating as a GCS."""

    def __init__(self, port: int, source_system: int = 255, source_component: int = 190) -> None:
        """Connect (udpout from an ephemeral port) and say hello with a heartbeat."""
        self.master = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}",
            source_system=source_system,
            source_component=source_component,
            dialect="ardupilotmega",
        )
        self.mav = self.master.mav
        self._last_beat = 0.0
        self.seen: list[Any] = []
        self.beat()

    def beat(self) -> None:
        """Send a GCS heartbeat (at most every 0.5 s from ``recv``)."""
        self._last_beat = time.monotonic()
        self.mav.heartbeat_send(
            mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
        )

    def recv(self, timeout_s: float) -> Any:
        """The next message (None after ``timeout_s``); heartbeats kept going."""
        if time.monotonic() - self._last_beat > 0.5:
            self.beat()
        message = self.master.recv_match(blocking=True, timeout=timeout_s)
        if message is not None:
            self.seen.append(message)
        return message

    def wait(
        self,
        kind: str | Sequence[str],
        condition: Callable[[Any], bool] = lambda m: True,
        timeout_s: float = 10.0,
        since: int | None = None,
    ) -> Any:
        """The first message of ``kind`` meeting ``condition``; AssertionError on timeout.

        ``since``: look first at the messages seen from that index on (``mark()``).
        """
        kinds = {kind} if isinstance(kind, str) else set(kind)
        if since is not None:
            for message in self.seen[since:]:
                if message.get_type() in kinds and condition(message):
                    return message
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            message = self.recv(min(0.2, max(0.01, deadline - time.monotonic())))
            if message is not None and message.get_type() in kinds and condition(message):
                return message
        raise AssertionError(f"no {sorted(kinds)} meeting the condition within {timeout_s} s")

    def mark(self) -> int:
        """An index into ``seen`` for ``wait(since=...)``."""
        return len(self.seen)

    def collect(self, kind: str, seconds: float) -> list[Any]:
        """Every message of ``kind`` for ``seconds`` of wall time."""
        out = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            message = self.recv(min(0.1, max(0.01, deadline - time.monotonic())))
            if message is not None and message.get_type() == kind:
                out.append(message)
        return out

    def command(
        self, command: int, *params: float, timeout_s: float = 5.0, target_component: int = 1
    ) -> Any:
        """COMMAND_LONG with params 1..7 (missing ones 0); the COMMAND_ACK for it."""
        p = [*params, *([0.0] * (7 - len(params)))]
        self.mav.command_long_send(1, target_component, command, 0, *p)
        return self.wait("COMMAND_ACK", lambda m: m.command == command, timeout_s)

    def close(self) -> None:
        """Close the socket."""
        self.master.close()


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Flat-earth distance [m] between two nearby points [deg]."""
    north = math.radians(lat2 - lat1) * 6371000.0
    east = math.radians(lon2 - lon1) * 6371000.0 * math.cos(math.radians(lat1))
    return math.hypot(north, east)
