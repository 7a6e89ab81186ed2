"""Messages in: what the vehicle does with each message a peer sends it.

``Inbound(host).handle(peer, message)`` carries out one message that is neither a
heartbeat nor part of the mission or parameter protocols (the host,
bridge.vehicle.vehicle.MavlinkVehicle, routes those): commands (COMMAND_LONG,
COMMAND_INT: bridge.vehicle.commands decides, this acknowledges to the sender),
SET_MODE, REQUEST_DATA_STREAM (the peer's streams: bridge.vehicle.streams), PING,
TIMESYNC, MANUAL_CONTROL (the sticks), SET_POSITION_TARGET_GLOBAL_INT (GUIDED).
MAVFTP is refused (NAK), so clients fall back to the plain parameter and mission
protocols; SETUP_SIGNING is refused with a STATUSTEXT. Messages addressed to
another system or component are counted (``not_for_us``) and ignored.
"""

import struct
from collections.abc import Callable
from typing import Any, ClassVar, Protocol

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Peer
from bridge.vehicle.commands import ACK_SENT, VehicleCommands
from bridge.vehicle.modes import Identity, decode_set_mode_message
from bridge.vehicle.streams import MAX_RATE_HZ, STREAMS, PeerStreams
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.modes import Mode, PilotInput

M = mavlink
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
STICK_FULL_SCALE = 1000.0  # MANUAL_CONTROL's x, y, r in +-1000, z in 0..1000


class InboundCounters(Protocol):
    """The counters the handlers keep (bridge.vehicle.vehicle.VehicleStats)."""

    commands: int
    unsupported: int
    not_for_us: int


class InboundHost(Protocol):
    """What the handlers need of the vehicle (bridge.vehicle.vehicle.MavlinkVehicle)."""

    sysid: int
    compid: int
    identity: Identity
    loop: FlightLoop | None
    commands: VehicleCommands

    @property
    def stats(self) -> InboundCounters:
        """The vehicle's counters."""

    def reply(self, peer: Peer | None, message: Any, record: bool = True) -> None:
        """Send ``message`` to ``peer`` (None: every peer)."""

    def ack(self, peer: Peer, command: int, result: int) -> None:
        """COMMAND_ACK to ``peer``."""

    def text(self, severity: int, text: str) -> None:
        """STATUSTEXT to every peer."""

    def guided(self, lat: float, lon: float, alt_rel: float) -> None:
        """GUIDED to (lat, lon [deg], alt above home [m])."""

    def streams(self, peer: Peer) -> PeerStreams:
        """The streams of ``peer`` (made with the default rates when new)."""


class Inbound:
    """The handlers of the module docstring, carried out on ``host``."""

    def __init__(self, host: InboundHost) -> None:
        """Handle messages for ``host``."""
        self.host = host

    def handle(self, peer: Peer, message: Any) -> None:
        """Carry out ``message`` from ``peer`` (a type without a handler: ignored).

        ValueError, TypeError, ArithmeticError or struct.error: a message no check
        foresaw (the host drops it and says so).
        """
        handler = self._HANDLERS.get(message.get_type())
        if handler is not None:
            handler(self, peer, message)

    def _for_us(self, message: Any) -> bool:
        ok = getattr(message, "target_system", 0) in (0, self.host.sysid) and getattr(
            message, "target_component", 0
        ) in (0, self.host.compid)
        if not ok:
            self.host.stats.not_for_us += 1
        return ok

    def _on_command(self, peer: Peer, message: Any) -> None:
        if not self._for_us(message):
            return
        self.host.stats.commands += 1
        is_int = message.get_type() == "COMMAND_INT"
        params = [message.param1, message.param2, message.param3, message.param4]
        if is_int:
            frame = message.frame
            params += [message.x, message.y, message.z]
        else:
            frame = M.MAV_FRAME_GLOBAL
            params += [message.param5, message.param6, message.param7]
        result = self.host.commands.execute(peer, message.command, params, frame, is_int)
        if result == M.MAV_RESULT_UNSUPPORTED:
            self.host.stats.unsupported += 1
        if result != ACK_SENT:
            self.host.ack(peer, message.command, result)

    def _on_request_data_stream(self, peer: Peer, message: Any) -> None:
        if not self._for_us(message):
            return
        ids = STREAMS.get(message.req_stream_id)
        if ids is None:
            return
        loop = self.host.loop
        assert loop is not None
        state = self.host.streams(peer)
        on = message.start_stop != 0 and message.req_message_rate > 0
        for msg_id in ids:
            if on:
                state.start(msg_id, 1.0 / min(MAX_RATE_HZ, message.req_message_rate), loop.time_s)
            else:
                state.stop(msg_id)

    def _on_set_mode(self, peer: Peer, message: Any) -> None:
        if message.target_system not in (0, self.host.sysid):
            self.host.stats.not_for_us += 1
            return
        mode = decode_set_mode_message(self.host.identity, message.base_mode, message.custom_mode)
        result = self.host.commands.set_mode(mode)
        self.host.ack(peer, M.MAVLINK_MSG_ID_SET_MODE, result)  # ArduPilot acks SET_MODE so

    def _on_ping(self, peer: Peer, message: Any) -> None:
        if message.target_system == 0 and message.target_component == 0:  # a request
            self.host.reply(
                peer,
                M.MAVLink_ping_message(
                    message.time_usec, message.seq, peer.system_id or 0, peer.component_id or 0
                ),
            )

    def _on_timesync(self, peer: Peer, message: Any) -> None:
        loop = self.host.loop
        assert loop is not None
        if message.tc1 == 0:  # a request: answer with our time [ns]
            self.host.reply(peer, M.MAVLink_timesync_message(int(loop.time_s * 1.0e9), message.ts1))

    def _on_ftp(self, peer: Peer, message: Any) -> None:
        """MAVFTP is not offered: NAK every request (clients fall back to the plain protocols)."""
        if message.target_system not in (0, self.host.sysid):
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
        self.host.reply(
            peer,
            M.MAVLink_file_transfer_protocol_message(
                0, peer.system_id or 0, peer.component_id or 0, list(reply)
            ),
        )

    def _on_manual_control(self, peer: Peer, message: Any) -> None:
        """MANUAL_CONTROL (x pitch, y roll, r yaw in +-1000, z throttle 0..1000) -> sticks."""
        if message.target not in (0, self.host.sysid):
            return

        loop = self.host.loop
        assert loop is not None

        def axis(v: int) -> float:
            return max(-1.0, min(1.0, v / STICK_FULL_SCALE))

        loop.autopilot.pilot = PilotInput(
            roll=axis(message.y),
            pitch=axis(message.x),
            yaw=axis(message.r),
            throttle=max(0.0, min(1.0, message.z / STICK_FULL_SCALE)),
        )

    def _on_position_target(self, peer: Peer, message: Any) -> None:
        """SET_POSITION_TARGET_GLOBAL_INT in GUIDED: fly to (and circle) that point."""
        loop = self.host.loop
        assert loop is not None
        if not self._for_us(message) or loop.autopilot.mode is not Mode.GUIDED:
            return
        if message.type_mask & POSITION_IGNORED == POSITION_IGNORED:
            return
        p = [0.0, 0.0, 0.0, 0.0, float(message.lat_int), float(message.lon_int), message.alt]
        target = self.host.commands.position(p, message.coordinate_frame, True)
        if target is not None:
            self.host.guided(*target)

    def _on_setup_signing(self, peer: Peer, message: Any) -> None:
        """SETUP_SIGNING is refused: a key over the network could be read on the way.

        ArduPilot takes it only over USB; here the key is given at start
        (``MavlinkVehicle(signing=...)``, ``sitl fly --signing-key FILE``).
        """
        if self._for_us(message):
            self.host.text(
                M.MAV_SEVERITY_WARNING, "SETUP_SIGNING refused: start with a signing key"
            )

    _HANDLERS: ClassVar[dict[str, Callable[["Inbound", Peer, Any], None]]] = {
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
