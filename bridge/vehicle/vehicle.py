"""The built-in autopilot as a MAVLink 2 vehicle for ground stations and SDKs.

``MavlinkVehicle(endpoints, sysid=1, compid=1, identity="ardupilot")`` is a Service
(bridge.run.service): the runner calls ``after_step(loop)`` after every physics step.
Every ``TICK_S`` of simulated time (and only then; the rest of the calls return at
once) it reads what arrived on its endpoints, answers it, and sends what is due:

- HEARTBEAT at 1 Hz (of simulated time, and of wall time at least, for the clients'
  link timeouts when slower than real time), and at once after a mode or arm change;
- the telemetry set (``DEFAULT_RATES_HZ``, simulated time), per peer, changed by
  MAV_CMD_SET_MESSAGE_INTERVAL (511) and REQUEST_DATA_STREAM;
- STATUSTEXT for every autopilot event (mode changes, waypoints, failsafes) and
  world event (touchdown, faults), MISSION_ITEM_REACHED and MISSION_CURRENT as the
  mission goes on, HOME_POSITION when home moves.

Commands (COMMAND_LONG and COMMAND_INT) are answered with a COMMAND_ACK addressed to
the sender, on the link it came from; unknown ones with MAV_RESULT_UNSUPPORTED.
Missions: bridge.vehicle.mission_protocol; parameters: bridge.vehicle.params_protocol over
sitl.autopilot.param_table. Any peer may talk at any time; several at once. GCS
heartbeats (MAV_TYPE_GCS) feed ``autopilot.gcs_heartbeat``. MAVFTP is refused (NAK),
so clients fall back to the plain parameter and mission protocols.

With ``signing`` (bridge.mavlink.signing) every frame out is signed and only signed
frames (and RADIO_STATUS) are accepted; the rest are counted and dropped.

``frame_sink(frame, outgoing)`` gets every frame in (False) and out (True), for the
tlog recorder. Pacing belongs to the runner; this never blocks.
"""

import math
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Endpoint, Peer, open_endpoints
from bridge.mavlink.link_parts import Counters
from bridge.mavlink.link_policy import DEFAULT_POLICY, LinkPolicy
from bridge.mavlink.signing import Signer, SigningConfig
from bridge.vehicle import telemetry
from bridge.vehicle.commands import ACK_SENT, VehicleCommands, is_message_id
from bridge.vehicle.mission_protocol import MissionHost, MissionProtocol
from bridge.vehicle.modes import decode_set_mode_message, identity_named
from bridge.vehicle.params_protocol import ParamsHost, ParamsProtocol
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode, PilotInput
from sitl.autopilot.param_table import ParamTable, SetResult
from sitl.autopilot.status import AutopilotEvent
from sitl.cursor import EventCursor
from sitl.geodesy import LocalFrame
from sitl.sensors import GpsReading
from sitl.sim.faults import ScheduledFault
from sitl.sim.world import Event as WorldEvent

TICK_S = 0.01  # simulated seconds between looks at the links (100 Hz)
M = mavlink
# Default rates [Hz of simulated time], near ArduPlane's SRx_ defaults and what
# MAVSDK and QGC ask for; HEARTBEAT is separate (1 Hz and on change).
DEFAULT_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: 2.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.2,
}
HEARTBEAT_S = 1.0  # simulated seconds, and wall seconds at most (clients' link timeouts)
MAX_RATE_HZ = 100.0  # one message per tick at most
# REQUEST_DATA_STREAM's stream ids -> the messages ArduPilot puts in them.
STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        M.MAVLINK_MSG_ID_GPS_RAW_INT,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
        M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
    ),
    M.MAV_DATA_STREAM_POSITION: (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (M.MAVLINK_MSG_ID_BATTERY_STATUS,),
}
STREAMS[M.MAV_DATA_STREAM_ALL] = tuple(m for ids in STREAMS.values() for m in ids)
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
)
# SET_POSITION_TARGET_GLOBAL_INT.type_mask bits that ignore the position (x, y, z).
POSITION_IGNORED = (
    M.POSITION_TARGET_TYPEMASK_X_IGNORE
    | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | M.POSITION_TARGET_TYPEMASK_Z_IGNORE
)
FTP_OPCODE_NAK = 129
FTP_ERROR_FAIL = 1
FTP_ERROR_FILE_NOT_FOUND = 10
FTP_OPEN_OPCODES = frozenset({3, 4, 6, 11, 14, 15})  # list dir, open RO/RW, create, CRC, ...
FTP_PAYLOAD_BYTES = 251
SEVERITY = {
    "warning": M.MAV_SEVERITY_WARNING,
    "failsafe": M.MAV_SEVERITY_CRITICAL,
    "crash": M.MAV_SEVERITY_EMERGENCY,
    "fence": M.MAV_SEVERITY_CRITICAL,
}
MISSION_EVENT_KINDS = ("reached", "passed")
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


class PeerState:
    """What the vehicle keeps per peer: its message intervals and next due times."""

    def __init__(self) -> None:
        """Start with the default rates."""
        self.interval_s: dict[int, float] = {m: 1.0 / hz for m, hz in DEFAULT_RATES_HZ.items()}
        self.due_s: dict[int, float] = {m: 0.0 for m in DEFAULT_RATES_HZ}
        self.is_gcs = False
        self.greeted = False  # sent its first heartbeat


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
    ) -> None:
        """Open the endpoints (pymavlink-style URLs); ValueError/OSError naming a bad one.

        ``signing``: sign every frame and accept only signed ones (bridge.mavlink.signing);
        ``links``: who may join the endpoints and where they bind (bridge.mavlink.endpoints).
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
        self.peer_states: dict[Peer, PeerState] = {}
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
        self.health = telemetry.Health()
        self._next_tick_s = -math.inf
        self._heartbeat_due_s = 0.0
        self._beat_wall_s = 0.0  # (slower than real time: still 1 Hz of wall time at least)
        self._sent_state: tuple[Mode, bool] | None = None
        self._events: EventCursor[AutopilotEvent] = EventCursor()
        self._world_events: EventCursor[WorldEvent] = EventCursor()
        self._seq_reported: int | None = None
        self._home_reported: LocalFrame | None = None
        self._last_gps: GpsReading | None = None
        self._text_id = 0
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
        self._report_events(loop)
        self._send_due(loop, now)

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
        self._events.skip(loop.autopilot.events)
        self._world_events.skip(loop.world.events)

    def _adopt(self, loop: FlightLoop) -> None:
        """The autopilot's mission (set by the runner, or by another service) on the wire."""
        self._items_adopted = loop.autopilot.mission_items
        self.missions.adopt(list(self._items_adopted), loop.autopilot.home)
        self._seq_reported = -1

    # --- sending
    def _state(self, peer: Peer) -> PeerState:
        state = self.peer_states.get(peer)
        if state is None:
            state = self.peer_states[peer] = PeerState()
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

    def _send_due(self, loop: FlightLoop, now: float) -> None:
        ap = loop.autopilot
        state = (ap.mode, ap.armed)
        wall = time.monotonic()
        if state != self._sent_state or now >= self._heartbeat_due_s or wall >= self._beat_wall_s:
            self._sent_state = state
            self._heartbeat_due_s = now + HEARTBEAT_S
            self._beat_wall_s = wall + HEARTBEAT_S
            self._broadcast(self._heartbeat(loop))
        self._report_mission_current(loop)
        self._report_home(loop)
        cache: dict[int, Any] = {}
        peers = self.peers
        if len(self.peer_states) > len(peers):  # forget the peers that left
            self.peer_states = {p: self.peer_states[p] for p in peers if p in self.peer_states}
        for peer in peers:
            peer_state = self._state(peer)
            if not peer_state.greeted:  # a new peer: a heartbeat now, not within a second
                peer_state.greeted = True
                self.reply(peer, self._heartbeat(loop), record=False)
            for msg_id, due in peer_state.due_s.items():
                if now < due:
                    continue
                interval = peer_state.interval_s[msg_id]
                peer_state.due_s[msg_id] = now + interval if due <= 0.0 else due + interval
                if peer_state.due_s[msg_id] < now:  # fell behind (a slow tick): no burst
                    peer_state.due_s[msg_id] = now + interval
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
            return self._mission_current(loop)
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

    # --- the mission as it goes on
    def _mission_current(self, loop: FlightLoop) -> Any:
        ap = loop.autopilot
        total = self.missions.total
        current = ap.current_seq
        if total == 0:
            state = M.MISSION_STATE_NO_MISSION
        elif ap.mission_complete:
            state = M.MISSION_STATE_COMPLETE
        elif current is None:
            state = M.MISSION_STATE_NOT_STARTED
        elif ap.mode is Mode.AUTO and ap.armed:
            state = M.MISSION_STATE_ACTIVE
        else:
            state = M.MISSION_STATE_PAUSED
        if current is None:
            current = self._last_index if ap.mission_complete else 0
        seq = self.missions.wire_seq(current) if total else 0
        return telemetry.mission_current(seq, total, state, ap.mode is Mode.AUTO)

    @property
    def _last_index(self) -> int:
        return max(0, self.missions.total - 1)

    def _report_mission_current(self, loop: FlightLoop) -> None:
        seq = loop.autopilot.current_seq
        if seq != self._seq_reported:
            self._seq_reported = seq
            self._broadcast(self._mission_current(loop))

    def _report_home(self, loop: FlightLoop) -> None:
        home = loop.autopilot.home
        if home is not None and home != self._home_reported:
            self._home_reported = home
            self._broadcast(telemetry.home_position(home, loop))

    def _report_events(self, loop: FlightLoop) -> None:
        for event in self._events.new(loop.autopilot.events):
            severity = SEVERITY.get(event.kind, M.MAV_SEVERITY_INFO)
            if event.seq is not None and event.kind in MISSION_EVENT_KINDS:
                # ArduPlane's words, in the wire numbering the ground stations use
                seq = self.missions.wire_seq(event.seq)
                distance = event.numbers.get("distance_m", math.nan)
                dist = f" dist {distance:.0f}m" if math.isfinite(distance) else ""
                self.text(severity, f"{event.kind.capitalize()} waypoint #{seq}{dist}")
                self._broadcast(M.MAVLink_mission_item_reached_message(seq))
            elif event.seq is not None and event.kind == "started":
                self.text(severity, f"Mission: item #{self.missions.wire_seq(event.seq)} started")
            else:
                self.text(severity, event.message)
        for world_event in self._world_events.new(loop.world.events):
            severity = SEVERITY.get(world_event.kind, M.MAV_SEVERITY_NOTICE)
            self.text(severity, world_event.message)

    def text(self, severity: int, text: str) -> None:
        """STATUSTEXT to every peer (chunked when long), with a fresh id."""
        self._text_id = (self._text_id + 1) % 65536 or 1
        for message in telemetry.statustext(severity, text, self._text_id):
            self.stats.statustexts += 1
            self._broadcast(message)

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
        state = self._state(peer)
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
            handler = self._HANDLERS.get(kind)
            if handler is not None:
                handler(self, peer, message)
        except (ValueError, TypeError, ArithmeticError, struct.error) as exc:
            # a message no check foresaw must not end the flight: say so, drop it
            self.stats.errors += 1
            self.last_error = f"{kind}: {exc!r}"
            self.text(M.MAV_SEVERITY_ERROR, f"{kind} from {peer} dropped: {exc}")

    def _for_us(self, message: Any) -> bool:
        ok = getattr(message, "target_system", 0) in (0, self.sysid) and getattr(
            message, "target_component", 0
        ) in (0, self.compid)
        if not ok:
            self.stats.not_for_us += 1
        return ok

    def _on_command(self, peer: Peer, message: Any) -> None:
        if not self._for_us(message):
            return
        self.stats.commands += 1
        is_int = message.get_type() == "COMMAND_INT"
        params = [message.param1, message.param2, message.param3, message.param4]
        if is_int:
            frame = message.frame
            params += [message.x, message.y, message.z]
        else:
            frame = M.MAV_FRAME_GLOBAL
            params += [message.param5, message.param6, message.param7]
        result = self.commands.execute(peer, message.command, params, frame, is_int)
        if result == M.MAV_RESULT_UNSUPPORTED:
            self.stats.unsupported += 1
        if result != ACK_SENT:
            self.ack(peer, message.command, result)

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
        state = self._state(peer)
        if interval_us == -1.0:
            state.due_s.pop(msg_id, None)
            state.interval_s.pop(msg_id, None)
            return M.MAV_RESULT_ACCEPTED
        if interval_us == 0.0:
            hz = DEFAULT_RATES_HZ.get(msg_id)
            if hz is None:
                state.due_s.pop(msg_id, None)
                state.interval_s.pop(msg_id, None)
                return M.MAV_RESULT_ACCEPTED
            interval_s = 1.0 / hz
        elif interval_us > 0.0:
            interval_s = max(interval_us * 1.0e-6, 1.0 / MAX_RATE_HZ)
        else:
            return M.MAV_RESULT_DENIED
        state.interval_s[msg_id] = interval_s
        state.due_s[msg_id] = loop.time_s
        return M.MAV_RESULT_ACCEPTED

    def get_interval(self, peer: Peer, msg_id_f: float) -> int:
        """MAV_CMD_GET_MESSAGE_INTERVAL: acknowledged, then MESSAGE_INTERVAL; ACK_SENT."""
        if not is_message_id(msg_id_f):
            return M.MAV_RESULT_DENIED
        msg_id = int(msg_id_f)
        interval = self._state(peer).interval_s.get(msg_id)
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            interval = HEARTBEAT_S
        us = -1 if interval is None else round(interval * 1.0e6)
        self.ack(peer, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_RESULT_ACCEPTED)
        self.reply(peer, M.MAVLink_message_interval_message(msg_id, us))
        return ACK_SENT

    def _on_request_data_stream(self, peer: Peer, message: Any) -> None:
        if not self._for_us(message):
            return
        ids = STREAMS.get(message.req_stream_id)
        if ids is None:
            return
        loop = self.loop
        assert loop is not None
        state = self._state(peer)
        on = message.start_stop != 0 and message.req_message_rate > 0
        for msg_id in ids:
            if on:
                state.interval_s[msg_id] = 1.0 / min(MAX_RATE_HZ, message.req_message_rate)
                state.due_s[msg_id] = loop.time_s
            else:
                state.interval_s.pop(msg_id, None)
                state.due_s.pop(msg_id, None)

    def _on_set_mode(self, peer: Peer, message: Any) -> None:
        if message.target_system not in (0, self.sysid):
            self.stats.not_for_us += 1
            return
        mode = decode_set_mode_message(self.identity, message.base_mode, message.custom_mode)
        result = self.commands.set_mode(mode)
        self.ack(peer, M.MAVLINK_MSG_ID_SET_MODE, result)  # ArduPilot acks SET_MODE so

    def _on_ping(self, peer: Peer, message: Any) -> None:
        if message.target_system == 0 and message.target_component == 0:  # a request
            self.reply(
                peer,
                M.MAVLink_ping_message(
                    message.time_usec, message.seq, peer.system_id or 0, peer.component_id or 0
                ),
            )

    def _on_timesync(self, peer: Peer, message: Any) -> None:
        loop = self.loop
        assert loop is not None
        if message.tc1 == 0:  # a request: answer with our time [ns]
            self.reply(peer, M.MAVLink_timesync_message(int(loop.time_s * 1.0e9), message.ts1))

    def _on_ftp(self, peer: Peer, message: Any) -> None:
        """MAVFTP is not offered: NAK every request (clients fall back to the plain protocols)."""
        if message.target_system not in (0, self.sysid):
            return
        payload = bytes(message.payload)
        if len(payload) < 12:
            return
        seq, session, opcode = struct.unpack_from("<HBB", payload)
        error = FTP_ERROR_FILE_NOT_FOUND if opcode in FTP_OPEN_OPCODES else FTP_ERROR_FAIL
        header = struct.pack(
            "<HBBBBBBI", (seq + 1) & 0xFFFF, session, FTP_OPCODE_NAK, 1, opcode, 0, 0, 0
        )
        reply = (header + bytes([error])).ljust(FTP_PAYLOAD_BYTES, b"\0")
        self.reply(
            peer,
            M.MAVLink_file_transfer_protocol_message(
                0, peer.system_id or 0, peer.component_id or 0, list(reply)
            ),
        )

    def _on_manual_control(self, peer: Peer, message: Any) -> None:
        """MANUAL_CONTROL (x pitch, y roll, r yaw in +-1000, z throttle 0..1000) -> sticks."""
        if message.target not in (0, self.sysid):
            return

        loop = self.loop
        assert loop is not None

        def axis(v: int) -> float:
            return max(-1.0, min(1.0, v / 1000.0))

        loop.autopilot.pilot = PilotInput(
            roll=axis(message.y),
            pitch=axis(message.x),
            yaw=axis(message.r),
            throttle=max(0.0, min(1.0, message.z / 1000.0)),
        )

    def _on_position_target(self, peer: Peer, message: Any) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT in GUIDED: fly to (and circle) that point."""
        loop = self.loop
        assert loop is not None
        if not self._for_us(message) or loop.autopilot.mode is not Mode.GUIDED:
            return
        if message.type_mask & POSITION_IGNORED == POSITION_IGNORED:
            return
        p = [0.0, 0.0, 0.0, 0.0, float(message.lat_int), float(message.lon_int), message.alt]
        target = self.commands.position(p, message.coordinate_frame, True)
        if target is not None:
            self.guided(*target)

    def _on_setup_signing(self, peer: Peer, message: Any) -> None:
        """SETUP_SIGNING is refused: a key over the network could be read on the way.

        ArduPilot takes it only over USB; here the key is given at start
        (``MavlinkVehicle(signing=...)``, ``sitl fly --signing-key FILE``).
        """
        if self._for_us(message):
            self.text(M.MAV_SEVERITY_WARNING, "SETUP_SIGNING refused: start with a signing key")

    _HANDLERS: ClassVar[dict[str, Callable[["MavlinkVehicle", Peer, Any], None]]] = {
        "COMMAND_LONG": _on_command,
        "COMMAND_INT": _on_command,
        "SET_MODE": _on_set_mode,
        "REQUEST_DATA_STREAM": _on_request_data_stream,
        "PING": _on_ping,
        "TIMESYNC": _on_timesync,
        "FILE_TRANSFER_PROTOCOL": _on_ftp,
        "MANUAL_CONTROL": _on_manual_control,
        "SET_POSITION_TARGET_GLOBAL_INT": _on_position_target,
        "SETUP_SIGNING": _on_setup_signing,
    }

    # --- hosts' callbacks
    def mission_current_changed(self) -> None:
        """MISSION_CURRENT at the next tick (the current item may have changed)."""
        self._seq_reported = -1

    def _home(self) -> LocalFrame | None:
        return self.loop.autopilot.home if self.loop is not None else None

    def _current_index(self) -> int | None:
        return self.loop.autopilot.current_seq if self.loop is not None else None

    def _apply_mission(self, items: list[MissionItem]) -> str | None:
        loop = self.loop
        assert loop is not None
        loop.autopilot.set_mission(items, loop.time_s)
        self._items_adopted = loop.autopilot.mission_items  # (the wire mission is the upload)
        self._seq_reported = -1  # MISSION_CURRENT at the next tick
        return None

    def set_current(self, index: int) -> None:
        """Mission item ``index`` current (ValueError if it cannot be); echo it."""
        loop = self.loop
        assert loop is not None
        loop.autopilot.set_current(index, loop.time_s)
        self._seq_reported = -1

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
