"""PX4's simulator link: a TCP server on 127.0.0.1:4560+N speaking MAVLink 2 (``common``).

PX4's simulator_mavlink connects as the client. The link knows no physics: it sends
the HIL message fields it is given (bridge.hil_messages) and keeps the last
HIL_ACTUATOR_CONTROLS it received (16 raw outputs, armed flag, count). Lockstep and
pacing are the runner's policy (bridge.px4_run); the link offers waits with a
timeout that block on the socket (select), never spin.

One PX4 at a time: a second connection while one is active is closed at once.
Frames that fail to parse are counted as malformed, messages the link has no use
for as foreign; both are dropped. pymavlink is imported with MAVLINK20=1 and the
``common`` dialect (pymavlink.dialects.v20.common).
"""

import math
import os
import select
import socket
import termios
import time
import tty
from dataclasses import dataclass
from typing import Any, Protocol

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

from bridge import hil_codec

BASE_PORT = 4560  # PX4 instance N connects to 4560 + N
SIM_SYSTEM_ID = 1  # the simulator speaks for the vehicle PX4 flies (PX4 SITL uses sysid 1)
SIM_COMPONENT_ID = 51  # MAV_COMP_ID_USER27 stands for "the simulator"
MODE_FLAG_SAFETY_ARMED = 128  # HIL_ACTUATOR_CONTROLS.mode bit while armed
RECV_BYTES = 65536
DEFAULT_BAUD = 921600  # PX4 HITL over USB (the rate is nominal on USB CDC)


class Stream(Protocol):
    """A connected byte stream: a TCP socket or a serial port."""

    def fileno(self) -> int:
        """The descriptor select() waits on."""
        ...

    def recv(self, n: int) -> bytes:
        """Up to n bytes; b"" when the other end is gone."""
        ...

    def sendall(self, data: bytes) -> None:
        """Write all of data."""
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
        self._fd = os.open(device, os.O_RDWR | os.O_NOCTTY)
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
        except OSError:
            return b""

    def sendall(self, data: bytes) -> None:
        """Write all of data (blocking)."""
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view) :]

    def close(self) -> None:
        """Close the device."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class Px4DisconnectedError(ConnectionError):
    """PX4 closed the connection (or it broke)."""


@dataclass
class LinkStats:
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

    def line(self) -> str:
        """One ``name=value`` line of every counter."""
        return " ".join(f"{k}={v}" for k, v in vars(self).items())


class _Sink:
    """The file pymavlink writes encoded frames to: a buffer, sent by ``Px4Link.flush``."""

    def __init__(self, link: "Px4Link") -> None:
        self._link = link
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.frames.append(data)


class Px4Link:
    """The TCP server end of PX4's simulator link (see the module docstring)."""

    def __init__(self, host: str = "127.0.0.1", port: int = BASE_PORT) -> None:
        """Bind and listen on host:port (port 0: an ephemeral port, see ``port``)."""
        self._server: socket.socket | None = socket.create_server((host, port), backlog=2)
        self._server.setblocking(False)
        self.host = host
        self.port: int = self._server.getsockname()[1]
        self._conn: Stream | None = None
        self._setup()

    @classmethod
    def serial(cls, device: str, baud: int = DEFAULT_BAUD) -> "Px4Link":
        """A link over a serial device (PX4 HITL): connected from the start, no server."""
        link = cls.__new__(cls)
        link._server = None
        link.host, link.port = device, baud
        link._conn = SerialStream(device, baud)
        link._setup()
        return link

    def _setup(self) -> None:
        self._sink = _Sink(self)
        self.mav = mavlink.MAVLink(
            self._sink, srcSystem=SIM_SYSTEM_ID, srcComponent=SIM_COMPONENT_ID
        )
        self.mav.robust_parsing = True
        self.stats = LinkStats()
        self.channels: tuple[float, ...] = (0.0,) * 16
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

    def close(self) -> None:
        """Close the connection and the server."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._server is not None:
            self._server.close()

    def flush(self) -> None:
        """Send the frames encoded since the last flush in one write (one syscall a step)."""
        if self._sink.frames:
            data = b"".join(self._sink.frames)
            self._sink.frames.clear()
            self._sendall(data)

    def _sendall(self, data: bytes) -> None:
        if self._conn is None:
            raise Px4DisconnectedError("not connected")
        try:
            self._conn.sendall(data)
        except OSError as error:
            self._drop()
            raise Px4DisconnectedError(f"send failed: {error}") from error

    def _drop(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    # -- sending (buffered until flush) --------------------------------------------------
    # The HIL messages are framed by bridge.hil_codec (pymavlink's bytes, a fraction of
    # its time); a signing link goes through pymavlink.
    def _queue(self, layout: hil_codec.MessageLayout, fields: dict[str, Any]) -> bool:
        """Queue the frame of ``fields``; False (nothing queued) on a signing link."""
        if self.mav.signing.sign_outgoing:
            return False
        self._sink.frames.append(hil_codec.encode(self.mav, layout, fields))
        return True

    def send_hil_sensor(self, fields: dict[str, Any]) -> None:
        """Queue one HIL_SENSOR (fields from bridge.hil_messages.hil_sensor)."""
        if not self._queue(hil_codec.HIL_SENSOR, fields):
            self.mav.hil_sensor_send(**fields)
        self.stats.hil_sensor_sent += 1

    def send_hil_gps(self, fields: dict[str, Any]) -> None:
        """Queue one HIL_GPS (fields from bridge.hil_messages.hil_gps)."""
        if not self._queue(hil_codec.HIL_GPS, fields):
            self.mav.hil_gps_send(**fields)
        self.stats.hil_gps_sent += 1

    def send_hil_state_quaternion(self, fields: dict[str, Any]) -> None:
        """Queue one HIL_STATE_QUATERNION (bridge.hil_messages.hil_state_quaternion)."""
        if not self._queue(hil_codec.HIL_STATE_QUATERNION, fields):
            self.mav.hil_state_quaternion_send(**fields)
        self.stats.hil_state_sent += 1

    # -- receiving --------------------------------------------------------------------
    def poll(self, timeout_s: float = 0.0) -> None:
        """Handle what arrives within ``timeout_s`` [s] (0: only what is waiting).

        Raises Px4DisconnectedError when PX4 has closed the connection.
        """
        if self._conn is None:
            raise Px4DisconnectedError("not connected")
        waiting = [self._conn] if self._server is None else [self._conn, self._server]
        ready, _, _ = select.select(waiting, [], [], max(0.0, timeout_s))
        if self._server is not None and self._server in ready:
            self._accept_one()
        if self._conn in ready:
            self._receive()

    def wait_for_actuators(self, seen: int, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] until more than ``seen`` HIL_ACTUATOR_CONTROLS came."""
        deadline = time.monotonic() + timeout_s
        while self.stats.actuator_controls <= seen:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            self.poll(remaining)
        return True

    def _receive(self) -> None:
        assert self._conn is not None
        try:
            data = self._conn.recv(RECV_BYTES)
        except OSError as error:
            self._drop()
            raise Px4DisconnectedError(f"receive failed: {error}") from error
        if not data:
            self._drop()
            raise Px4DisconnectedError("PX4 closed the connection")
        # Lockstep's usual read is one or a few HIL_ACTUATOR_CONTROLS and nothing else:
        # parsed here; anything else (or a frame pymavlink has begun) goes to pymavlink.
        answers = None if self.mav.buf_len() else hil_codec.actuator_controls_frames(data)
        if answers is not None:
            for values in answers:
                self._on_actuator_controls(hil_codec.controls_of(values), values[-1], values[1])
            self.flush()
            return
        try:
            messages = self.mav.parse_buffer(data) or []
        except mavlink.MAVError:
            self.stats.malformed += 1
            return
        for message in messages:
            self._handle(message)
        self.flush()  # answers (COMMAND_ACK) go out at once

    def _handle(self, message: Any) -> None:
        kind = message.get_type()
        if kind == "BAD_DATA":
            self.stats.malformed += 1
        elif kind == "HIL_ACTUATOR_CONTROLS":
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
