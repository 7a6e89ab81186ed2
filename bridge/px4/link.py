"""PX4's simulator link: a TCP server on 127.0.0.1:4560+N speaking MAVLink 2 (``common``).

PX4's simulator_mavlink connects as the client. The link knows no physics: it sends
the HIL message fields it is given (bridge.px4.hil_messages) and keeps the last
HIL_ACTUATOR_CONTROLS it received (16 raw outputs, armed flag, count). Lockstep and
pacing are the runner's policy (bridge.px4.run); the link offers waits with a
timeout that block on the socket (select), never spin.

One PX4 at a time: a second connection while one is active is closed at once.
A PX4 that stops reading is disconnected: every write must be taken in full within
``send_timeout_s`` (SEND_TIMEOUT_S, 1 s, by default), else the link drops the
connection, counts it (``send_timeouts``) and raises Px4SendTimeoutError, a
Px4DisconnectedError: the session ends as when PX4 leaves. (Without it, once the
kernel's buffers are full, a peer that stops reading blocks the simulator for ever.)
Frames that fail to parse are counted as malformed, messages the link has no use
for as foreign; both are dropped. The messages are ``common`` ones, framed and
parsed with bridge.mavlink.dialect (``ardupilotmega``, which includes ``common``).

The lockstep path costs two system calls a step: one non-blocking ``send`` (every
frame due, concatenated) and one blocking ``recv_into`` a preallocated buffer with a kernel
receive timeout (``Px4Link._await``); a read that is nothing but whole
HIL_ACTUATOR_CONTROLS frames is parsed by bridge.px4.hil_codec straight from that
buffer, anything else by pymavlink.
"""

import contextlib
import math
import os
import select
import socket
import struct
import termios
import time
import tty
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.link_parts import Counters, FrameBuffer, WritableStream, send_within
from bridge.px4 import hil_codec
from bridge.px4.hil_messages import HIL_GPS_ORDER, HIL_SENSOR_ORDER, HIL_STATE_QUATERNION_ORDER

BASE_PORT = 4560  # PX4 instance N connects to 4560 + N
SIM_SYSTEM_ID = 1  # the simulator speaks for the vehicle PX4 flies (PX4 SITL uses sysid 1)
SIM_COMPONENT_ID = 51  # MAV_COMP_ID_USER27 stands for "the simulator"
MODE_FLAG_SAFETY_ARMED = 128  # HIL_ACTUATOR_CONTROLS.mode bit while armed
RECV_BYTES = 65536
SERVER_CHECK_S = 0.05  # wall time between looks at the server socket in lockstep waits
DEFAULT_BAUD = 921600  # PX4 HITL over USB (the rate is nominal on USB CDC)
# A write PX4 has not taken in full within this [s] disconnects it. The clock starts
# only once the kernel's buffers are full (hundreds of kB on loopback: thousands of
# steps of ~150 bytes, seconds of a PX4 that reads nothing): 1 s more is a hundred of
# Gazebo's 10 ms lockstep waits, and a stuck peer is told apart from a hung simulator.
SEND_TIMEOUT_S = 1.0


class Stream(WritableStream, Protocol):
    """A connected byte stream: a TCP socket or a serial port (written as any link's)."""

    def recv(self, n: int) -> bytes:
        """Up to n bytes; b"" when the other end is gone."""
        ...

    def recv_into(self, buffer: bytearray) -> int:
        """Read into ``buffer``; the byte count, 0 when the other end is gone."""
        ...

    def close(self) -> None:
        """Release the stream."""
        ...


class SerialStream:
    """A serial device (HITL) opened raw at a baud rate, with the socket calls used here."""

    def __init__(self, device: str, baud: int = DEFAULT_BAUD) -> None:
        """Open ``device`` raw, 8N1, at ``baud`` [bit/s]."""
        speed = getattr(termios, f"B{baud}", None)
        if speed is None:
            raise ValueError(f"unsupported baud rate {baud}")
        # non-blocking: reads come after poll() says there is data, writes take what fits
        self._fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            tty.setraw(self._fd)
            attributes = termios.tcgetattr(self._fd)
            attributes[4] = attributes[5] = speed  # ispeed, ospeed
            termios.tcsetattr(self._fd, termios.TCSANOW, attributes)
        except termios.error:
            os.close(self._fd)
            raise

    def fileno(self) -> int:
        """The device's descriptor."""
        return self._fd

    def recv(self, n: int) -> bytes:
        """Up to n bytes; b"" when the other end hung up (EIO on a pty)."""
        try:
            return os.read(self._fd, n)
        except BlockingIOError:
            raise  # (nothing to read yet: not a hang-up)
        except OSError:
            return b""

    def recv_into(self, buffer: bytearray) -> int:
        """Read into ``buffer``; 0 when the other end hung up (EIO on a pty)."""
        try:
            return os.readv(self._fd, [buffer])
        except BlockingIOError:
            raise  # (nothing to read yet: not a hang-up)
        except OSError:
            return 0

    def send(self, data: memoryview, flags: int = 0) -> int:
        """Write what fits now (never blocks: the device is non-blocking); the byte count."""
        return os.write(self._fd, data)

    def close(self) -> None:
        """Close the device."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class Px4DisconnectedError(ConnectionError):
    """PX4 closed the connection (or it broke)."""


class Px4SendTimeoutError(Px4DisconnectedError):
    """PX4 stopped reading: a write was not taken within the send timeout; disconnected."""


@dataclass
class LinkStats(Counters):
    """Counters of one session."""

    hil_sensor_sent: int = 0
    hil_gps_sent: int = 0
    hil_state_sent: int = 0
    actuator_controls: int = 0
    heartbeats: int = 0
    commands: int = 0
    malformed: int = 0
    foreign: int = 0
    refused_connections: int = 0
    rejected_controls: int = 0
    lockstep_timeouts: int = 0
    send_timeouts: int = 0  # PX4 did not read within the send timeout: disconnected


class Px4Link:
    """The TCP server end of PX4's simulator link (see the module docstring)."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = BASE_PORT, send_timeout_s: float = SEND_TIMEOUT_S
    ) -> None:
        """Bind and listen on host:port (port 0: an ephemeral port, see ``port``).

        ``send_timeout_s`` [s]: a write PX4 has not taken in full by then disconnects it.
        """
        self.send_timeout_s = send_timeout_s
        self._server: socket.socket | None = socket.create_server((host, port), backlog=2)
        self._server.setblocking(False)
        self.host = host
        self.port: int = self._server.getsockname()[1]
        self._conn: Stream | None = None
        self._setup()

    @classmethod
    def serial(
        cls, device: str, baud: int = DEFAULT_BAUD, send_timeout_s: float = SEND_TIMEOUT_S
    ) -> "Px4Link":
        """A link over a serial device (PX4 HITL): connected from the start, no server."""
        link = cls.__new__(cls)
        link.send_timeout_s = send_timeout_s
        link._server = None
        link.host, link.port = device, baud
        link._conn = SerialStream(device, baud)
        link._setup()
        return link

    def _setup(self) -> None:
        self._sink = FrameBuffer()
        self.mav = mavlink.MAVLink(
            self._sink, srcSystem=SIM_SYSTEM_ID, srcComponent=SIM_COMPONENT_ID
        )
        self.mav.robust_parsing = True
        self._sensor = hil_codec.Encoder(self.mav, hil_codec.HIL_SENSOR, HIL_SENSOR_ORDER)
        self._gps = hil_codec.Encoder(self.mav, hil_codec.HIL_GPS, HIL_GPS_ORDER)
        self._state = hil_codec.Encoder(
            self.mav, hil_codec.HIL_STATE_QUATERNION, HIL_STATE_QUATERNION_ORDER
        )
        self._rx = bytearray(RECV_BYTES)  # every read lands here: no bytes object a step
        self._rcvtimeo_s = math.inf  # the connection's SO_RCVTIMEO [s] (inf: none)
        self._parser_busy = False  # pymavlink's parser holds bytes of an unfinished frame
        self._server_checked_at = 0.0  # time.monotonic() of the last look at the server
        self._poller = select.poll()
        for stream in (self._conn, self._server):
            if stream is not None:
                self._poller.register(stream.fileno(), select.POLLIN)
        self.stats = LinkStats()
        self.channels: tuple[float, ...] = (0.0,) * 16
        self.answer_time_usec = -1  # time_usec of the last HIL_ACTUATOR_CONTROLS
        self.armed = False
        self.lockstep_flag = False
        self.state_interval_us: int | None = None  # HIL_STATE_QUATERNION interval PX4 asked for

    # -- connection -------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        """True while a PX4 is connected."""
        return self._conn is not None

    def accept(self, timeout_s: float | None = None) -> bool:
        """Wait for PX4 to connect (None: as long as it takes); True when connected."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while self._conn is None:
            assert self._server is not None
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([self._server], [], [], remaining)
            if ready:
                self._accept_one()
            elif deadline is not None:
                return False
        return True

    def _accept_one(self) -> None:
        assert self._server is not None
        try:
            conn, _ = self._server.accept()
        except BlockingIOError:
            return
        if self._conn is not None:
            conn.close()  # one PX4 at a time
            self.stats.refused_connections += 1
            return
        conn.setblocking(True)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn = conn
        self._rcvtimeo_s = math.inf  # (none set: blocking reads block)
        self._poller.register(conn.fileno(), select.POLLIN)

    def close(self) -> None:
        """Close the connection and the server."""
        self._drop()
        if self._server is not None:
            self._forget(self._server)
            self._server.close()

    def flush(self) -> None:
        """Send the frames encoded since the last flush in one write (one syscall a step)."""
        if self._sink.frames:
            data = b"".join(self._sink.frames)
            self._sink.frames.clear()
            self._sendall(data)

    def _sendall(self, data: bytes) -> None:
        """Write all of ``data`` within ``send_timeout_s``, or disconnect PX4.

        ``send_within`` (bridge.mavlink.link_parts). Px4DisconnectedError when the stream broke,
        Px4SendTimeoutError (counted in ``send_timeouts``) when PX4 did not read in
        time.
        """
        conn = self._conn
        if conn is None:
            raise Px4DisconnectedError("not connected")
        try:
            unsent = send_within(conn, data, self.send_timeout_s)
        except OSError as error:
            self._drop()
            raise Px4DisconnectedError(f"send failed: {error}") from error
        if unsent:
            self.stats.send_timeouts += 1
            self._drop()
            raise Px4SendTimeoutError(
                f"PX4 did not read for {self.send_timeout_s:g} s (send timeout, "
                f"{unsent} bytes unsent)"
            )

    def _drop(self) -> None:
        if self._conn is not None:
            self._forget(self._conn)
            self._conn.close()
            self._conn = None

    def _forget(self, stream: Stream) -> None:
        with contextlib.suppress(KeyError, ValueError):  # (never registered, or closed)
            self._poller.unregister(stream.fileno())

    # -- sending (buffered until flush) --------------------------------------------------
    # The HIL messages come as tuples of values (bridge.px4.hil_messages.*_values) framed by
    # bridge.px4.hil_codec (pymavlink's bytes, a fraction of its time); a signing link goes
    # through pymavlink.
    def _queue(self, encoder: hil_codec.Encoder, values: Sequence[Any]) -> None:
        if self.mav.signing.sign_outgoing:
            getattr(self.mav, f"{encoder.layout.name.lower()}_send")(**encoder.fields(values))
        else:
            self._sink.frames.append(encoder.frame(values))

    def send_hil_sensor(self, values: Sequence[Any]) -> None:
        """Queue one HIL_SENSOR (bridge.px4.hil_messages.hil_sensor_values)."""
        self._queue(self._sensor, values)
        self.stats.hil_sensor_sent += 1

    def send_hil_gps(self, values: Sequence[Any]) -> None:
        """Queue one HIL_GPS (bridge.px4.hil_messages.hil_gps_values)."""
        self._queue(self._gps, values)
        self.stats.hil_gps_sent += 1

    def send_hil_state_quaternion(self, values: Sequence[Any]) -> None:
        """Queue one HIL_STATE_QUATERNION (bridge.px4.hil_messages.hil_state_quaternion_values)."""
        self._queue(self._state, values)
        self.stats.hil_state_sent += 1

    # -- receiving --------------------------------------------------------------------
    def poll(self, timeout_s: float = 0.0) -> None:
        """Handle what arrives within ``timeout_s`` [s] (0: only what is waiting).

        Raises Px4DisconnectedError when PX4 has closed the connection.
        """
        if self._conn is None:
            raise Px4DisconnectedError("not connected")
        # poll's timeout is in ms, rounded up (never a busy wait on a sub-ms remainder)
        ready = self._poller.poll(timeout_s * 1e3 if timeout_s > 0.0 else 0)
        if not ready:
            return
        conn_fd = self._conn.fileno()
        for fd, _ in ready:
            if fd == conn_fd:
                self._receive()
            elif self._server is not None and fd == self._server.fileno():
                self._accept_one()

    def wait_for_actuators(self, seen: int, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] until more than ``seen`` HIL_ACTUATOR_CONTROLS came."""
        if self.stats.actuator_controls > seen:
            return True
        deadline = time.monotonic() + timeout_s
        while self.stats.actuator_controls <= seen:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            self._await(remaining)
        return True

    def wait_for_answer_time(self, time_usec: int, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] for a HIL_ACTUATOR_CONTROLS stamped >= ``time_usec``."""
        if self.answer_time_usec >= time_usec:
            return True
        deadline = time.monotonic() + timeout_s
        while self.answer_time_usec < time_usec:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            self._await(remaining)
        return True

    def _await(self, timeout_s: float) -> None:
        """Handle what arrives within ``timeout_s`` [s]: the lockstep wait.

        On a TCP connection a blocking ``recv_into`` with a kernel receive timeout
        (SO_RCVTIMEO; EAGAIN when it expires) waits for PX4's answer in one system
        call instead of poll + recv (4 us less a step here). The timeout is set only
        when the wait's length changes by more than half, so one read lasts at most
        twice ``timeout_s`` (and Linux rounds it up to its tick). The server socket
        is not watched meanwhile: it is looked at before a wait once SERVER_CHECK_S
        have passed since the last look (a second connection is refused a little
        later, never left waiting). A serial device waits in poll().
        """
        conn = self._conn
        if type(conn) is not socket.socket:
            self.poll(timeout_s)
            return
        if self._server is not None:
            now = time.monotonic()
            if now - self._server_checked_at >= SERVER_CHECK_S:
                self._server_checked_at = now
                self._check_server()
        if not (0.5 * self._rcvtimeo_s <= timeout_s <= self._rcvtimeo_s):
            self._rcvtimeo_s = timeout_s
            seconds, microseconds = divmod(max(1, math.ceil(timeout_s * 1e6)), 1_000_000)
            conn.setsockopt(
                socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", seconds, microseconds)
            )
        self._receive()

    def _check_server(self) -> None:
        """Refuse a connection waiting on the server socket, if any."""
        assert self._server is not None
        ready = select.select([self._server], [], [], 0.0)[0]
        if ready:
            self._accept_one()

    def _receive(self) -> None:
        assert self._conn is not None
        try:
            n = self._conn.recv_into(self._rx)
        except BlockingIOError:  # a receive timeout (SO_RCVTIMEO) expired: nothing came
            return
        except OSError as error:
            self._drop()
            raise Px4DisconnectedError(f"receive failed: {error}") from error
        if not n:
            self._drop()
            raise Px4DisconnectedError("PX4 closed the connection")
        # Lockstep's usual read is one or a few HIL_ACTUATOR_CONTROLS and nothing else:
        # parsed here; anything else (or a frame pymavlink has begun) goes to pymavlink.
        answers = None if self._parser_busy else hil_codec.parse_actuator_controls(self._rx, n)
        if answers is not None:
            count, values = answers  # (only the last one's outputs and flags are kept)
            self.channels = values[2:18]
            self.answer_time_usec = values[0]
            self.armed = bool(values[18] & MODE_FLAG_SAFETY_ARMED)
            self.lockstep_flag = bool(values[1] & 1)
            self.stats.actuator_controls += count
            if self._sink.frames:
                self.flush()
            return
        try:
            messages = self.mav.parse_buffer(bytes(self._rx[:n])) or []
        except mavlink.MAVError:
            self.stats.malformed += 1
            return
        finally:
            self._parser_busy = self.mav.buf_len() > 0  # (it holds the start of a frame)
        for message in messages:
            self._handle(message)
        self.flush()  # answers (COMMAND_ACK) go out at once

    def _handle(self, message: Any) -> None:
        kind = message.get_type()
        if kind == "BAD_DATA":
            self.stats.malformed += 1
        elif kind == "HIL_ACTUATOR_CONTROLS":
            self.answer_time_usec = message.time_usec
            self._on_actuator_controls(
                tuple(float(c) for c in message.controls), message.mode, message.flags
            )
        elif kind == "HEARTBEAT":
            self.stats.heartbeats += 1
        elif kind == "COMMAND_LONG" and message.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.stats.commands += 1
            self._set_interval(message)
        else:
            self.stats.foreign += 1

    def _on_actuator_controls(self, channels: tuple[float, ...], mode: int, flags: int) -> None:
        """Keep PX4's 16 outputs, its armed and lockstep flags; count the answer."""
        self.channels = channels
        self.armed = bool(mode & MODE_FLAG_SAFETY_ARMED)
        self.lockstep_flag = bool(flags & 1)
        self.stats.actuator_controls += 1

    def _set_interval(self, message: Any) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: param1 message id, param2 interval [us]."""
        result = mavlink.MAV_RESULT_UNSUPPORTED
        if round(message.param1) == mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            interval = message.param2
            if math.isfinite(interval) and interval > 0:
                self.state_interval_us = round(interval)
            elif interval == -1:
                self.state_interval_us = None
            result = mavlink.MAV_RESULT_ACCEPTED
        self.mav.command_ack_send(
            message.command, result, 0, 0, message.get_srcSystem(), message.get_srcComponent()
        )
