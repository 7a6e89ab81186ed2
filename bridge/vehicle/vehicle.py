"""The built-in autopilot as a MAVLink 2 vehicle for ground stations and SDKs.

``MavlinkVehicle(endpoints, sysid=1, compid=1, identity="ardupilot")`` is a Service
(bridge.run.service): the runner calls ``after_step(loop)`` after every physics step.
Every ``TICK_S`` of simulated time (and only then; the rest of the calls return at
once) it reads what arrived on its endpoints, answers it, and sends what is due:

- HEARTBEAT at 1 Hz (of simulated time, and of wall time at least, for the clients'
  link timeouts when slower than real time), and at once after a mode or arm change;
- the telemetry set (bridge.vehicle.streams: ``DEFAULT_RATES_HZ``), per peer,
  changed by MAV_CMD_SET_MESSAGE_INTERVAL (511) and REQUEST_DATA_STREAM;
- STATUSTEXT for every autopilot event and world event, MISSION_ITEM_REACHED and
  MISSION_CURRENT as the mission goes on, HOME_POSITION when home moves
  (bridge.vehicle.reports).

A rate of R Hz is R per simulated second and at most R per wall second (the smaller
schedule, bridge.vehicle.streams): at real time nothing is held back; at ``--speed
max`` a station gets what it asked for per wall second, not hundreds of times more.
Events, command acks and the mission and parameter protocols' replies are never
held back.

Commands (COMMAND_LONG and COMMAND_INT, bridge.vehicle.commands) are answered with a
COMMAND_ACK addressed to the sender, on the link it came from; unknown ones with
MAV_RESULT_UNSUPPORTED. The other messages: bridge.vehicle.inbound. Missions:
bridge.vehicle.mission_protocol; parameters: bridge.vehicle.params_protocol over
sitl.autopilot.param_table. Any peer may talk at any time; several at once. GCS
heartbeats (MAV_TYPE_GCS) feed ``autopilot.gcs_heartbeat``.

With ``signing`` (bridge.mavlink.signing) every frame out is signed and only signed
frames (and RADIO_STATUS) are accepted; the rest are counted and dropped.

``frame_sink(frame, outgoing)`` gets every frame in (False) and out (True), for the
tlog recorder. Pacing the simulation belongs to the runner; this never blocks.
``clock`` is the wall clock [s] the streams are held to (``time.monotonic``).
"""

import math
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Endpoint, Peer, open_endpoints
from bridge.mavlink.link_parts import Counters
from bridge.mavlink.link_policy import DEFAULT_POLICY, LinkPolicy
from bridge.mavlink.signing import Signer, SigningConfig
from bridge.vehicle import telemetry
from bridge.vehicle.commands import ACK_SENT, VehicleCommands, is_message_id
from bridge.vehicle.inbound import Inbound
from bridge.vehicle.mission_protocol import MissionHost, MissionProtocol
from bridge.vehicle.modes import identity_named
from bridge.vehicle.params_protocol import ParamsHost, ParamsProtocol
from bridge.vehicle.reports import Reports
from bridge.vehicle.streams import (
    DEFAULT_RATES_HZ,
    HEARTBEAT_S,
    LOOK_KEY,
    LOOK_WALL_S,
    TICK_S,
    PeerStreams,
    WallGate,
    interval_for,
)
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.param_table import ParamTable, SetResult
from sitl.geodesy import LocalFrame
from sitl.sensors import GpsReading
from sitl.sim.faults import ScheduledFault

M = mavlink
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
)
SOURCE_NAME = "sitl"  # AUTOPILOT_VERSION.flight_custom_version (8 bytes)
# MAV_COMP_ID_MISSIONPLANNER: MAVSDK ignores systems using it (its own GCS id).
GCS_COMPID = 190


@dataclass
class VehicleStats(Counters):
    """Counters of the vehicle's links."""

    received: int = 0
    sent: int = 0
    commands: int = 0
    unsupported: int = 0
    malformed: int = 0
    unknown_ids: int = 0
    not_for_us: int = 0
    signature_rejected: int = 0  # unsigned or badly signed frames on a signed link
    statustexts: int = 0
    errors: int = 0  # messages whose handling failed (dropped, with a STATUSTEXT)


class MavlinkVehicle:
    """The vehicle on the network (module docstring); implements bridge.run.service.Service."""

    def __init__(
        self,
        endpoints: Sequence[str],
        *,
        sysid: int = 1,
        compid: int = 1,
        identity: str = "ardupilot",
        frame_sink: Callable[[bytes, bool], None] | None = None,
        signing: SigningConfig | None = None,
        links: LinkPolicy = DEFAULT_POLICY,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """Open the endpoints (pymavlink-style URLs); ValueError/OSError naming a bad one.

        ``signing``: sign every frame and accept only signed ones (bridge.mavlink.signing);
        ``links``: who may join the endpoints and where they bind (bridge.mavlink.endpoints);
        ``clock``: the wall clock [s] that holds the streams (module docstring).
        """
        if not 1 <= sysid <= 254:
            raise ValueError(f"sysid {sysid}: must be 1..254")
        if not 1 <= compid <= 255 or compid == GCS_COMPID:
            raise ValueError(f"compid {compid}: must be 1..255 and not {GCS_COMPID}")
        self.identity = identity_named(identity)
        self.sysid = sysid
        self.compid = compid
        self.frame_sink = frame_sink
        self.signer = Signer(signing) if signing is not None else None
        self.endpoints: list[Endpoint] = open_endpoints(
            list(endpoints), sysid, compid, self.signer, links
        )
        self.stats = VehicleStats()
        self.peer_states: dict[Peer, PeerStreams] = {}
        self.clock = clock
        self.loop: FlightLoop | None = None
        self.missions = MissionProtocol(
            MissionHost(
                reply=self.reply,
                apply=self._apply_mission,
                home=self._home,
                current=self._current_index,
                set_current=self.set_current,
                guided=self.guided,
                text=self._text_info,
                params=lambda: None if self.loop is None else self.loop.autopilot.params,
            ),
            self.identity.home_at_seq0,
            (sysid, compid),
        )
        self.params: ParamsProtocol | None = None
        self.commands = VehicleCommands(self)
        self.inbound = Inbound(self)
        self.reports = Reports(self._broadcast, self.missions, self.stats)
        self.health = telemetry.Health()
        self._next_tick_s = -math.inf
        self._heartbeat_due_s = 0.0
        self._beat_wall_s = 0.0  # (slower than real time: still 1 Hz of wall time at least)
        # faster than real time: looks at the links and heartbeats held to their rates
        # per wall second (bridge.vehicle.streams)
        self._gate = WallGate()
        self._sent_state: tuple[Mode, bool] | None = None
        self._last_gps: GpsReading | None = None
        self._items_adopted: Sequence[MissionItem] | None = None
        self.last_error: str | None = None  # the last message whose handling failed, why
        self._closed = False

    # --- the Service
    def after_step(self, loop: FlightLoop) -> None:
        """Look at the links every TICK_S of simulated time (see the module docstring)."""
        if loop.readings:
            for reading in loop.readings:
                if type(reading) is GpsReading:
                    self._last_gps = reading
        now = loop.time_s
        if now < self._next_tick_s and not loop.ended:  # (ended: simulated time stands still)
            return
        wall = self.clock()
        if not self._gate.allow(LOOK_KEY, LOOK_WALL_S, wall):  # faster than LOOKS_WALL_HZ
            return
        self._next_tick_s = now + TICK_S
        if self.loop is not loop:
            self._start(loop)
        if loop.autopilot.mission_items is not self._items_adopted:  # set by someone else
            self._adopt(loop)
        for endpoint in self.endpoints:
            for peer, message in endpoint.poll():
                self._receive(peer, message)
        self._count_link_errors()
        self.missions.poll()
        assert self.params is not None
        self.params.poll()
        self.reports.events(loop)
        self._send_due(loop, now, wall)

    def close(self) -> None:
        """Close every socket (once)."""
        if self._closed:
            return
        self._closed = True
        for endpoint in self.endpoints:
            endpoint.close()
        if self.signer is not None:
            self.signer.save()

    @property
    def peers(self) -> list[Peer]:
        """Every peer of every endpoint."""
        return [p for e in self.endpoints for p in e.peers]

    # --- start
    def _start(self, loop: FlightLoop) -> None:
        self.loop = loop
        steady = loop.world.config.steady_wind
        self.params = ParamsProtocol(
            ParamTable(loop.autopilot.params, wind=(steady.speed_mps, steady.from_deg)),
            ParamsHost(reply=self.reply, text=self._text_info, applied=self._apply_params),
            (self.sysid, self.compid),
        )
        self._adopt(loop)
        self.reports.start(loop)

    def _adopt(self, loop: FlightLoop) -> None:
        """The autopilot's mission (set by the runner, or by another service) on the wire."""
        self._items_adopted = loop.autopilot.mission_items
        self.missions.adopt(list(self._items_adopted), loop.autopilot.home)
        self.reports.mission_current_changed()

    # --- sending
    def streams(self, peer: Peer) -> PeerStreams:
        """The streams of ``peer`` (made with the default rates when new)."""
        state = self.peer_states.get(peer)
        if state is None:
            state = self.peer_states[peer] = PeerStreams()
        return state

    def reply(self, peer: Peer | None, message: Any, record: bool = True) -> None:
        """Send to one peer (None: to every peer); ``record``: the frame to the sink too."""
        if peer is None:
            self._broadcast(message)
            return
        sink = self._sink_out if self.frame_sink is not None and record else None
        self.stats.sent += peer.endpoint.send(message, peer, sink)

    def _broadcast(self, message: Any) -> None:
        """Send to every peer; the recorder gets the message once (the first peer's frame)."""
        recorded = self.frame_sink is None

        def sink_once(frame: bytes) -> None:
            nonlocal recorded
            if not recorded:
                recorded = True
                self._sink_out(frame)

        for endpoint in self.endpoints:
            self.stats.sent += endpoint.send(message, None, sink_once)

    def _sink_out(self, frame: bytes) -> None:
        assert self.frame_sink is not None
        self.frame_sink(frame, True)

    def _heartbeat(self, loop: FlightLoop) -> Any:
        ap = loop.autopilot
        return telemetry.heartbeat(self.identity, ap.mode, ap.armed, telemetry.system_status(loop))

    def _send_due(self, loop: FlightLoop, now: float, wall: float) -> None:
        """Heartbeat, mission progress and the streams due now (``wall``: wall clock [s])."""
        ap = loop.autopilot
        state = (ap.mode, ap.armed)
        changed = state != self._sent_state
        periodic = wall >= self._beat_wall_s or (
            now >= self._heartbeat_due_s
            and self._gate.allow(M.MAVLINK_MSG_ID_HEARTBEAT, HEARTBEAT_S, wall)
        )
        if changed or periodic:
            self._sent_state = state
            self._heartbeat_due_s = now + HEARTBEAT_S
            self._beat_wall_s = wall + HEARTBEAT_S
            self._broadcast(self._heartbeat(loop))
        self.reports.progress(loop)
        cache: dict[int, Any] = {}
        peers = self.peers
        if len(self.peer_states) > len(peers):  # forget the peers that left
            self.peer_states = {p: self.peer_states[p] for p in peers if p in self.peer_states}
        for peer in peers:
            peer_state = self.streams(peer)
            if not peer_state.greeted:  # a new peer: a heartbeat now, not within a second
                peer_state.greeted = True
                self.reply(peer, self._heartbeat(loop), record=False)
            for msg_id in peer_state.due(now, wall):
                fresh = msg_id not in cache
                if fresh:
                    cache[msg_id] = self.build(msg_id, loop)
                message = cache[msg_id]
                if message is not None:
                    self.reply(peer, message, record=fresh)  # (recorded once, not per peer)

    def build(self, msg_id: int, loop: FlightLoop) -> Any:
        """The telemetry message ``msg_id`` now (None if the vehicle cannot give it)."""
        home = loop.autopilot.home
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            return self._heartbeat(loop)
        if msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
            return telemetry.sys_status(loop, self.health, self._fence_breached(loop))
        if msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            return telemetry.extended_sys_state(loop)
        if msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            # none until the estimator has settled: a position of 0, 0 (and the field's
            # elevation below home) would reach MAVSDK and MAVProxy as a real one
            if not loop.active:
                return None
            home_alt = home.alt_msl_m if home is not None else 0.0
            return telemetry.global_position_int(telemetry.snapshot(loop), home_alt)
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE:
            return telemetry.attitude(telemetry.snapshot(loop))
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            return telemetry.attitude_quaternion(telemetry.snapshot(loop))
        if msg_id == M.MAVLINK_MSG_ID_GPS_RAW_INT:
            return telemetry.gps_raw_int(loop, self._last_gps)
        if msg_id == M.MAVLINK_MSG_ID_VFR_HUD:
            return telemetry.vfr_hud(telemetry.snapshot(loop))
        if msg_id == M.MAVLINK_MSG_ID_BATTERY_STATUS:
            return telemetry.battery_status()
        if msg_id == M.MAVLINK_MSG_ID_MISSION_CURRENT:
            return self.reports.mission_current(loop)
        if msg_id == M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT:
            return telemetry.nav_controller_output(loop)
        if msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
            return telemetry.home_position(home, loop) if home is not None else None
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self.autopilot_version()
        return None

    def autopilot_version(self) -> Any:
        """AUTOPILOT_VERSION: the capabilities, the identity's version, a uid from the ids."""
        uid = (self.sysid << 8) | self.compid
        return M.MAVLink_autopilot_version_message(
            CAPABILITIES,
            self.identity.flight_sw_version,
            0,
            0,
            0,
            list(SOURCE_NAME.encode().ljust(8, b"\0")),
            [0] * 8,
            [0] * 8,
            0,
            0,
            uid,
            [0] * 18,
        )

    def _fence_breached(self, loop: FlightLoop) -> bool:
        radius = getattr(loop.autopilot.params, "fence_radius_m", 0.0)
        home = loop.autopilot.home
        if radius <= 0.0 or home is None:
            return False
        north, east = home.to_ne(loop.estimate.lat_deg, loop.estimate.lon_deg)
        return math.hypot(north, east) > radius

    def text(self, severity: int, text: str) -> None:
        """STATUSTEXT to every peer (chunked when long), with a fresh id."""
        self.reports.text(severity, text)

    def _text_info(self, text: str) -> None:
        self.text(M.MAV_SEVERITY_WARNING, text)

    # --- receiving
    def _count_link_errors(self) -> None:
        self.stats.malformed = sum(e.malformed for e in self.endpoints)
        self.stats.unknown_ids = sum(e.unknown for e in self.endpoints)
        self.stats.signature_rejected = sum(e.signature_rejected for e in self.endpoints)

    def _receive(self, peer: Peer, message: Any) -> None:
        self.stats.received += 1
        if self.frame_sink is not None:
            self.frame_sink(bytes(message.get_msgbuf()), False)
        state = self.streams(peer)
        kind = message.get_type()
        loop = self.loop
        assert loop is not None and self.params is not None
        if kind == "HEARTBEAT":
            if message.type == M.MAV_TYPE_GCS:
                state.is_gcs = True
                loop.autopilot.gcs_heartbeat(loop.time_s)
            return
        try:
            if self.missions.handle(peer, message) or self.params.handle(peer, message):
                return
            self.inbound.handle(peer, message)
        except (ValueError, TypeError, ArithmeticError, struct.error) as exc:
            # a message no check foresaw must not end the flight: say so, drop it
            self.stats.errors += 1
            self.last_error = f"{kind}: {exc!r}"
            self.text(M.MAV_SEVERITY_ERROR, f"{kind} from {peer} dropped: {exc}")

    def ack(self, peer: Peer, command: int, result: int) -> None:
        """COMMAND_ACK of ``command`` with ``result`` (MAV_RESULT), addressed to ``peer``."""
        self.reply(
            peer,
            M.MAVLink_command_ack_message(
                command, result, 0, 0, peer.system_id or 0, peer.component_id or 0
            ),
        )

    def set_interval(self, peer: Peer, msg_id_f: float, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL for ``peer`` [us; 0 default, -1 off]; MAV_RESULT."""
        if not is_message_id(msg_id_f) or not math.isfinite(interval_us):
            return M.MAV_RESULT_DENIED
        msg_id = int(msg_id_f)
        loop = self.loop
        assert loop is not None
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            return M.MAV_RESULT_DENIED  # always 1 Hz (and at once on changes)
        if msg_id not in DEFAULT_RATES_HZ and self.build(msg_id, loop) is None:
            return M.MAV_RESULT_UNSUPPORTED
        interval_s = interval_for(msg_id, interval_us)
        if interval_s is None:
            self.streams(peer).stop(msg_id)
        elif math.isnan(interval_s):
            return M.MAV_RESULT_DENIED
        else:
            self.streams(peer).start(msg_id, interval_s, loop.time_s)
        return M.MAV_RESULT_ACCEPTED

    def get_interval(self, peer: Peer, msg_id_f: float) -> int:
        """MAV_CMD_GET_MESSAGE_INTERVAL: acknowledged, then MESSAGE_INTERVAL; ACK_SENT."""
        if not is_message_id(msg_id_f):
            return M.MAV_RESULT_DENIED
        msg_id = int(msg_id_f)
        interval = self.streams(peer).interval_s.get(msg_id)
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            interval = HEARTBEAT_S
        us = -1 if interval is None else round(interval * 1.0e6)
        self.ack(peer, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_RESULT_ACCEPTED)
        self.reply(peer, M.MAVLink_message_interval_message(msg_id, us))
        return ACK_SENT

    # --- hosts' callbacks
    def mission_current_changed(self) -> None:
        """MISSION_CURRENT at the next tick (the current item may have changed)."""
        self.reports.mission_current_changed()

    def _home(self) -> LocalFrame | None:
        return self.loop.autopilot.home if self.loop is not None else None

    def _current_index(self) -> int | None:
        return self.loop.autopilot.current_seq if self.loop is not None else None

    def _apply_mission(self, items: list[MissionItem]) -> str | None:
        loop = self.loop
        assert loop is not None
        loop.autopilot.set_mission(items, loop.time_s)
        self._items_adopted = loop.autopilot.mission_items  # (the wire mission is the upload)
        self.reports.mission_current_changed()  # MISSION_CURRENT at the next tick
        return None

    def set_current(self, index: int) -> None:
        """Mission item ``index`` current (ValueError if it cannot be); echo it."""
        loop = self.loop
        assert loop is not None
        loop.autopilot.set_current(index, loop.time_s)
        self.reports.mission_current_changed()

    def guided(self, lat: float, lon: float, alt_rel: float) -> None:
        """GUIDED to (lat, lon [deg], ``alt_rel`` [m above home]); NaN lat/lon: here."""
        loop = self.loop
        assert loop is not None
        e = loop.estimate
        if not math.isfinite(lat) or not math.isfinite(lon):
            lat, lon = e.lat_deg, e.lon_deg
        loop.autopilot.set_guided_target(lat, lon, alt_rel)
        if loop.autopilot.mode is not Mode.GUIDED:
            loop.autopilot.set_mode(Mode.GUIDED, loop.time_s)

    def _apply_params(self, result: SetResult) -> None:
        loop = self.loop
        assert loop is not None
        if result.params is not None:
            loop.autopilot.params = result.params
        for fault in result.faults:
            loop.world.inject(ScheduledFault(fault.name, loop.time_s, fault.value))
            sensor = fault.name.partition("-")[0]
            failing = not fault.name.endswith("restore")
            if fault.name in ("engine", "engine-restore"):
                sensor = "engine"
            if fault.name in ("gps-loss", "gps-restore"):
                continue
            if failing:
                self.health.failed.add(sensor)
            else:
                self.health.failed.discard(sensor)
        if result.wind is not None:
            speed, from_deg = result.wind
            loop.world.set_wind(speed, from_deg % 360.0)
