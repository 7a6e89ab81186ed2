"""The built-in autopilot as PX4: PX4's side of the simulator link, flown by our autopilot.

``sitl autopilot --connect tcp:HOST:PORT`` connects to ``sitl fly --autopilot px4``
(or any simulator that serves PX4's link, docs/PROTOCOL.md section 1) exactly as PX4's
simulator_mavlink does: a TCP client that retries until the simulator listens, one
HEARTBEAT (MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_PX4: the simulator sees the peer it was
written for), a SET_MESSAGE_INTERVAL for HIL_STATE_QUATERNION (PX4 asks for it too,
for its ground-truth log), then one HIL_ACTUATOR_CONTROLS for EVERY HIL_SENSOR:
time_usec echoing the sensor's, the controls mapped to output channels by the
aircraft's channel map (sitl.profile.actuators.channels_from_controls), mode 128 (armed) while
the autopilot is armed (all zero otherwise, as PX4), flags 0.

One HIL step is a HIL_SENSOR and what the simulator sends with it (HIL_GPS with the
same time_usec, then HIL_STATE_QUATERNION). ``HilAutopilot.step`` is the in-process
recipe (sitl.autopilot.flight.loop.FlightLoop.step) on decoded messages: the readings the
HIL_SENSOR's fields_updated bits and the HIL_GPS carry -> Estimator (or, with
``use_truth``, the HIL_STATE_QUATERNION as the estimate) -> Autopilot.update at its
loop rate (``loop_rate_hz``, 50 Hz; the controls held between updates, every step
answered) -> the channels. A step is answered when its HIL_STATE_QUATERNION
arrives, when the next HIL_SENSOR arrives, or when every byte received has been
parsed and nothing more is waiting (a simulator that sends no state): in lockstep
the simulator sends a step in one write and waits for the answer, so nothing of the
step comes later.

Until the estimator has a fix and ``settle_s`` of simulated time have passed the
autopilot holds its start controls (FlightLoop's rule). The simulator, for its part,
free-runs on ITS start controls until the first answer arrives (docs/PROTOCOL.md), so
that stretch lasts as long as the first answer takes in wall time; holding the same
controls (``air_start_controls``: the simulator's air-start trim) makes the flight
independent of it. ``warm_up`` takes the first step's one-off costs before
connecting, so the first answer comes within a step or two anyway.

The client's clock is the simulator's: time_usec of HIL_SENSOR, never the wall clock
(the wall clock only bounds the connection attempts and the wait for data, and times
the run for its report). The same simulator run gives the same flight, up to the
float32 rounding of the held start controls in the one or two steps the simulator
flies its own (float64) copy of them: 1e-5 apart (any log column) after 40 s.
"""

import math
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.link_parts import Counters, FrameBuffer, send_within
from bridge.mavlink.url import LinkUrlError, UrlProblem, parse_link_url
from bridge.px4.hil_decode import (
    HilDecodeError,
    HilFrameReader,
    HilState,
    gps_reading,
    hil_state,
    sensor_readings,
)
from bridge.px4.link import SEND_TIMEOUT_S
from sitl.autopilot.autopilot import Autopilot
from sitl.autopilot.estimator import Estimate, Estimator
from sitl.autopilot.flight.history import FlightHistory, RowSink
from sitl.autopilot.flight.log import log_row
from sitl.autopilot.flight.loop import DEFAULT_SETTLE_S
from sitl.autopilot.flight.summary import FlightSummary
from sitl.autopilot.mission.builders import circuit
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import AutopilotParams, params_for
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.actuators import N_CHANNELS, channels_from_controls
from sitl.profile.aircraft import AircraftProfile
from sitl.sensors import (
    AccelReading,
    AirspeedReading,
    BaroReading,
    GpsFixType,
    GpsReading,
    GyroReading,
    MagReading,
    Reading,
)

PX4_SYSTEM_ID = 1  # PX4 SITL instance 0 is system 1
PX4_COMPONENT_ID = 1  # MAV_COMP_ID_AUTOPILOT1
MODE_FLAG_SAFETY_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # 128
ACTUATOR_FLAGS = 0
# HIL_STATE_QUATERNION interval asked for [us]: shorter than a 250 Hz step, so the
# simulator sends one with every step (PX4 asks for 5000 us; on truth we fly on it).
STATE_INTERVAL_US = 1000
CONNECT_RETRY_S = 0.1  # between connection attempts (PX4 retries likewise)
DEFAULT_CONNECT_TIMEOUT_S = 60.0
DEFAULT_IDLE_TIMEOUT_S = 60.0  # no byte from the simulator for this long [s]: give up
RECV_BYTES = 65536
RECORD_EVERY = 10  # one log row per 10 steps, as FlightLoop (25 Hz at 250 Hz)
# An autopilot update is due this early [s] (HIL times are whole microseconds).
UPDATE_TIME_TOLERANCE_S = 1e-9
US_PER_S = 1e6
EXIT_OK = 0
EXIT_FAILED = 1


class ConnectError(ConnectionError):
    """The simulator did not accept the connection in time."""


class StalledError(ConnectionError):
    """The simulator did not read what we sent within ``SEND_TIMEOUT_S``."""


class IdleError(ConnectionError):
    """The simulator sent nothing for the idle timeout."""


def parse_connect(text: str) -> tuple[str, int]:
    """``tcp:HOST:PORT`` (bridge.mavlink.url) -> (host, port); ValueError names what is wrong."""
    try:
        url = parse_link_url(text, ("tcp",))
    except LinkUrlError as error:
        if error.problem is UrlProblem.PORT:
            raise ValueError(f"--connect: {error}") from None
        raise ValueError(f"--connect must be tcp:HOST:PORT, got {text!r}") from None
    return url.host, url.port


@dataclass(frozen=True)
class ClientConfig:
    """What the autopilot flies: aircraft, mission, home, truth or sensors.

    ``home`` None: the first GPS fix (on truth: the first state), lat/lon and its
    altitude MSL. ``params`` None: ``params_for(aircraft.name)``. Until the
    estimator has a fix and ``settle_s`` [s] of simulated time have passed, ``hold``
    is flown (None: the params' trim throttle and elevator, as FlightLoop holds).
    """

    aircraft: AircraftProfile
    mission: tuple[MissionItem, ...] | None = None  # None: ``builders.circuit(home)``
    home: LocalFrame | None = None
    use_truth: bool = False
    params: AutopilotParams | None = None
    settle_s: float = DEFAULT_SETTLE_S
    hold: Controls | None = None
    record_every: int = RECORD_EVERY
    seed: int = 0  # the client draws no random numbers: the seed only labels the run


def air_start_controls(aircraft: AircraftProfile, home: LocalFrame) -> Controls:
    """The controls ``sitl fly --autopilot px4 --air-start`` starts with at this home.

    The simulator trims its air start (bridge.px4.run.build_world: AIR_START_SPEED_MPS
    at AIR_START_HEIGHT_M above the field) and flies that trim until the autopilot's
    first answer arrives. Held by the autopilot as well, the start does not depend on
    how long that takes.
    """
    from bridge.px4.run import FlyRequest, build_world  # (the simulator's own recipe)

    request = FlyRequest(
        aircraft=aircraft,
        air_start=True,
        lat_deg=home.lat_deg,
        lon_deg=home.lon_deg,
        field_elevation_m=home.alt_msl_m,
    )
    _, controls = build_world(request)
    return controls


def estimate_from_state(state: HilState, home_lat_lon_deg: tuple[float, float]) -> Estimate:
    """The simulator's truth (HIL_STATE_QUATERNION) as an Estimate (Estimate.from_truth).

    The calibrated airspeed is the indicated (equivalent) airspeed the message carries.
    """
    return Estimate.exact(
        time_s=state.time_s,
        quaternion=state.quaternion,
        rates_body_radps=state.angular_rate_body_radps,
        lat_deg=state.lat_deg,
        lon_deg=state.lon_deg,
        alt_msl_m=state.alt_msl_m,
        velocity_ned_mps=state.velocity_ned_mps,
        airspeed_mps=state.true_airspeed_mps,
        calibrated_airspeed_mps=state.indicated_airspeed_mps,
        home_lat_lon_deg=home_lat_lon_deg,
    )


@dataclass
class HilStep:
    """One HIL step: the HIL_SENSOR's time [us], its readings (and GPS), the state."""

    time_usec: int
    readings: list[Reading]
    state: HilState | None = None


class HilAutopilot:
    """The recipe of one step on decoded HIL messages (no sockets; module docstring).

    Its log is kept as FlightLoop's (sitl.autopilot.flight.history.FlightHistory):
    the figures of every row, the last rows in memory, every row to ``log_sink``.
    """

    def __init__(self, config: ClientConfig, log_sink: RowSink | None = None) -> None:
        """An autopilot that has seen nothing; it is built once the home is known."""
        self.config = config
        self.params = config.params or params_for(config.aircraft.name)
        self.home = config.home
        self.estimator = None if config.use_truth else Estimator()
        self.autopilot: Autopilot | None = None
        if self.home is not None:
            self.autopilot = self._autopilot(self.home)
        self.held = config.hold or Controls(
            elevator=self.params.trim_elevator, throttle=self.params.trim_throttle
        )
        self.controls = self.held
        self.active = False
        self.steps = 0
        self.time_s = 0.0
        self.last_state: HilState | None = None
        self.estimate: Estimate | None = None
        self._next_update_s = -math.inf  # the autopilot's next update [s, HIL time]
        self._last_update_s: float | None = None
        self.history = FlightHistory(sink=log_sink)

    def _autopilot(self, home: LocalFrame) -> Autopilot:
        mission = self.config.mission
        items = circuit(home) if mission is None else mission
        return Autopilot(self.params, items, home, mode=Mode.AUTO)

    @property
    def armed(self) -> bool:
        """The armed bit to send: the autopilot's (armed from the start, as in-process)."""
        return self.autopilot is None or self.autopilot.armed

    def step(self, hil: HilStep) -> tuple[list[float], bool]:
        """Estimate, decide when due; the 16 output channels and the armed flag for this step.

        The estimator takes every reading; the autopilot updates at its loop rate
        (``params.loop_rate_hz``) on the HIL clock, the controls held in between, as
        in-process (sitl.autopilot.flight.loop).
        """
        self.steps += 1
        self.time_s = hil.time_usec / US_PER_S
        if hil.state is not None:
            self.last_state = hil.state
        estimate = self._estimate(hil)
        if (
            self.active
            and estimate is not None
            and self.time_s + UPDATE_TIME_TOLERANCE_S >= self._next_update_s
        ):
            assert self.autopilot is not None
            rate = self.params.loop_rate_hz
            last, self._last_update_s = self._last_update_s, self.time_s
            dt_s = 1.0 / rate if last is None else self.time_s - last
            self.controls = self.autopilot.update(estimate, dt_s)
            self._next_update_s = (
                math.floor((self.time_s + UPDATE_TIME_TOLERANCE_S) * rate) + 1.0
            ) / rate
        if self.steps % self.config.record_every == 0:
            status = self.autopilot.status if self.active and self.autopilot else None
            self.history.append(
                log_row(
                    self.time_s,
                    self.active,
                    status,
                    self.controls,
                    self.home,
                    hil.state,
                    estimate,
                )
            )
        if not self.armed:
            return [0.0] * N_CHANNELS, False  # PX4: all zero while disarmed
        return channels_from_controls(self.config.aircraft.actuators, self.controls), True

    def _estimate(self, hil: HilStep) -> Estimate | None:
        """The estimate of the step (None before there is one); sets ``active``."""
        if self.estimator is None:  # on truth
            state = hil.state
            if state is None:
                return None
            self._home_from(state.lat_deg, state.lon_deg, state.alt_msl_m)
            assert self.home is not None
            self.estimate = estimate_from_state(state, (self.home.lat_deg, self.home.lon_deg))
            self.active = True
            return self.estimate
        update = self.estimator.update
        for reading in hil.readings:
            update(reading)
            if (
                self.autopilot is None
                and isinstance(reading, GpsReading)
                and reading.fix_type >= GpsFixType.FIX_3D
            ):  # the first fix is the home
                self._home_from(reading.lat_deg, reading.lon_deg, reading.alt_msl_m)
        self.estimate = self.estimator.estimate()
        if not self.active and self.estimator.home is not None and self.autopilot is not None:
            self.active = self.time_s >= self.config.settle_s
        return self.estimate

    def _home_from(self, lat_deg: float, lon_deg: float, alt_msl_m: float) -> None:
        if self.home is None:
            self.home = LocalFrame(lat_deg, lon_deg, alt_msl_m)
        if self.autopilot is None:
            self.autopilot = self._autopilot(self.home)

    def log(self) -> np.ndarray:
        """The kept log rows (C_* columns of sitl.autopilot.flight.log): the last ones."""
        return self.history.rows()

    def summary(self) -> FlightSummary:
        """The flight's figures (every row), measured as in-process (FlightLoop.summary)."""
        events = self.autopilot.events if self.autopilot is not None else []
        return self.history.summary(events)


@dataclass
class ClientStats(Counters):
    """Counters of one session."""

    hil_sensor: int = 0
    hil_gps: int = 0
    hil_state: int = 0
    first_state_step: int = 0  # the HIL_SENSOR count at the first HIL_STATE (0: none yet)
    answers: int = 0
    acks: int = 0
    malformed: int = 0
    foreign: int = 0


def connect(host: str, port: int, timeout_s: float) -> socket.socket:
    """A TCP connection to host:port, retried every CONNECT_RETRY_S until ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            sock = socket.create_connection((host, port), timeout=CONNECT_RETRY_S * 10)
        except OSError as error:
            if time.monotonic() + CONNECT_RETRY_S > deadline:
                raise ConnectError(
                    f"no simulator accepted tcp:{host}:{port} within {timeout_s:g} s ({error})"
                ) from error
            time.sleep(CONNECT_RETRY_S)  # waiting for the simulator to listen
            continue
        sock.setblocking(True)
        sock.settimeout(None)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return sock


@dataclass
class ClientResult:
    """A finished session: the autopilot, counters, why it ended and its wall time [s]."""

    pilot: HilAutopilot
    stats: ClientStats
    ended: str
    wall_s: float
    acks: list[tuple[int, int]] = field(default_factory=list)  # (command, result)


class HilClient:
    """PX4's end of the simulator link, answered by a HilAutopilot (module docstring)."""

    def __init__(self, sock: socket.socket, pilot: HilAutopilot) -> None:
        """Speak MAVLink 2 (common) as PX4 (system 1, component 1) on ``sock``."""
        self.sock = sock
        self.pilot = pilot
        self._sink = FrameBuffer()
        self.mav = mavlink.MAVLink(
            self._sink, srcSystem=PX4_SYSTEM_ID, srcComponent=PX4_COMPONENT_ID
        )
        self.mav.robust_parsing = True
        self._reader = HilFrameReader(self.mav)  # pymavlink for all but the HIL messages
        self.stats = ClientStats()
        self.acks: list[tuple[int, int]] = []
        self._pending: HilStep | None = None
        self._orphans: list[Reading] = []  # HIL_GPS before its HIL_SENSOR

    def start(self) -> None:
        """PX4's greeting: one HEARTBEAT and the HIL_STATE_QUATERNION request."""
        self.mav.heartbeat_send(
            mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_PX4, 0, 0, mavlink.MAV_STATE_STANDBY
        )
        self.mav.command_long_send(
            0, 0, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
            mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, STATE_INTERVAL_US, 0, 0, 0, 0, 0,
        )  # fmt: skip
        self._flush()

    def _flush(self) -> None:
        if self._sink.frames:
            data = b"".join(self._sink.frames)
            self._sink.frames.clear()
            unsent = send_within(self.sock, data, SEND_TIMEOUT_S)
            if unsent:
                raise StalledError(
                    f"the simulator did not read for {SEND_TIMEOUT_S:g} s ({unsent} bytes unsent)"
                )

    def run(
        self,
        idle_timeout_s: float = DEFAULT_IDLE_TIMEOUT_S,
        progress: Callable[[float], None] | None = None,
    ) -> str:
        """Answer the simulator until it disconnects; returns why the session ended."""
        while True:
            ready, _, _ = select.select([self.sock], [], [], idle_timeout_s)
            if not ready:
                raise IdleError(f"no data from the simulator for {idle_timeout_s:g} s")
            try:
                data = self.sock.recv(RECV_BYTES)
            except OSError as error:
                return f"connection lost ({error})"
            if not data:
                return "simulator disconnected"
            self._receive(data)
            if self._pending is not None and self._reader.pending == 0 and not self._waiting():
                self._answer()
            try:
                self._flush()
            except OSError as error:
                return f"connection lost ({error})"
            if progress is not None:
                progress(self.pilot.time_s)

    def _waiting(self) -> bool:
        ready, _, _ = select.select([self.sock], [], [], 0.0)
        return bool(ready)

    def _receive(self, data: bytes) -> None:
        try:
            messages = self._reader.read(data)
        except mavlink.MAVError:
            self.stats.malformed += 1
            return
        for message in messages:
            self._handle(message)

    def _handle(self, message: Any) -> None:
        kind = message.get_type()
        if kind == "HIL_SENSOR":
            self.stats.hil_sensor += 1
            if self._pending is not None:
                self._answer()
            readings = sensor_readings(message)
            self._pending = HilStep(int(message.time_usec), readings + self._orphans)
            self._orphans = []
        elif kind == "HIL_GPS":
            self.stats.hil_gps += 1
            gps = gps_reading(message)
            if self._pending is not None:
                self._pending.readings.append(gps)
            else:
                self._orphans.append(gps)
        elif kind == "HIL_STATE_QUATERNION":
            self.stats.hil_state += 1
            if not self.stats.first_state_step:
                self.stats.first_state_step = self.stats.hil_sensor
            try:
                state = hil_state(message)
            except HilDecodeError:  # (a null quaternion): counted and dropped
                self.stats.malformed += 1
                return
            pending = self._pending
            if pending is not None and pending.state is None:
                pending.state = state
                self._answer()  # the state is the last message of a step
        elif kind == "COMMAND_ACK":
            self.stats.acks += 1
            self.acks.append((int(message.command), int(message.result)))
        elif kind == "BAD_DATA":
            self.stats.malformed += 1
        else:
            self.stats.foreign += 1

    def _answer(self) -> None:
        """Step the autopilot on the pending step and queue its HIL_ACTUATOR_CONTROLS."""
        step, self._pending = self._pending, None
        assert step is not None
        channels, armed = self.pilot.step(step)
        mode = MODE_FLAG_SAFETY_ARMED if armed else 0
        self.mav.hil_actuator_controls_send(step.time_usec, channels, mode, ACTUATOR_FLAGS)
        self.stats.answers += 1


# A synthetic first step for ``warm_up``: a level aircraft at rest in ISA sea-level air.
_WARM_UP_GRAVITY_MPS2 = 9.80665
_WARM_UP_FIELD_GAUSS = (0.25, 0.0, 0.4)
_WARM_UP_PRESSURE_PA = 101325.0
_WARM_UP_TEMPERATURE_K = 288.15
_WARM_UP_GPS_SIGMA_M = 1.0


def warm_up(config: ClientConfig) -> None:
    """Run a throwaway autopilot through one synthetic step (at the home, if known).

    The first step's one-off costs (the WMM coefficients, lazily imported code) would
    otherwise delay the answer to the simulator's first HIL_SENSOR by ~0.2 s, and the
    simulator free-runs on its own start controls until that answer comes.
    """
    home = config.home or LocalFrame(0.0, 0.0, 0.0)
    t = 1.0 / US_PER_S
    readings: list[Reading] = [
        AccelReading(t, (0.0, 0.0, -_WARM_UP_GRAVITY_MPS2)),
        GyroReading(t, (0.0, 0.0, 0.0)),
        MagReading(t, _WARM_UP_FIELD_GAUSS),
        BaroReading(t, _WARM_UP_PRESSURE_PA, _WARM_UP_TEMPERATURE_K),
        AirspeedReading(t, 0.0),
        GpsReading(
            t, GpsFixType.FIX_3D, 10, home.lat_deg, home.lon_deg, home.alt_msl_m,
            (0.0, 0.0, 0.0), 0.0, None, _WARM_UP_GPS_SIGMA_M, _WARM_UP_GPS_SIGMA_M, 0.1,
        ),
    ]  # fmt: skip
    pilot = HilAutopilot(replace(config, settle_s=0.0))
    pilot.step(HilStep(1, readings))
    pilot.step(HilStep(2, readings[:2]))


def run_client(
    config: ClientConfig,
    host: str,
    port: int,
    *,
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S,
    idle_timeout_s: float = DEFAULT_IDLE_TIMEOUT_S,
    progress: Callable[[float], None] | None = None,
    log_sink: RowSink | None = None,
) -> ClientResult:
    """Connect, greet, answer until the simulator leaves (ConnectError, IdleError).

    ``log_sink`` gets every log row (HilAutopilot), the last ones before this returns.
    """
    warm_up(config)
    sock = connect(host, port, connect_timeout_s)
    pilot = HilAutopilot(config, log_sink)
    client = HilClient(sock, pilot)
    start = time.perf_counter()
    try:
        client.start()
        ended = client.run(idle_timeout_s, progress)
    finally:
        sock.close()
        pilot.history.flush()
    return ClientResult(pilot, client.stats, ended, time.perf_counter() - start, client.acks)
