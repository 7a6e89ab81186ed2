"""A lockstep peer that speaks PX4's side of the simulator link with pymavlink.

Connects as a TCP client (as PX4's simulator_mavlink does), sends one HEARTBEAT
(autopilot 12), asks for HIL_STATE_QUATERNION every 5000 us with COMMAND_LONG
SET_MESSAGE_INTERVAL, and answers every HIL_SENSOR with HIL_ACTUATOR_CONTROLS
(all zero while disarmed; flags bit 0 lockstep; mode bit 128 while armed).
``hold(k)`` can make it slow: the answer to sensor k (0-based) only after that many
seconds (noting whether the simulator sent anything meanwhile), or never (inf).
Answers carry the time_usec of the sensor they answer, as PX4 SITL's do
(``stamped=False``: time_usec 0, a peer whose answers tell nothing of the sensor).
"""

import math
import os
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

PX4_SYSTEM_ID = 1
PX4_COMPONENT_ID = 1


@dataclass
class PeerLog:
    sensor_time_usec: list[int] = field(default_factory=list)
    sensor_fields: list[int] = field(default_factory=list)
    sensors: list[object] = field(default_factory=list)
    gps: list[object] = field(default_factory=list)
    states: list[object] = field(default_factory=list)
    acks: list[object] = field(default_factory=list)
    answers_sent: int = 0
    # (sensors received) - (answers sent) at the receipt of each HIL_SENSOR
    lag_at_sensor: list[int] = field(default_factory=list)
    # sensor k held -> whether the simulator sent more while its answer was held
    sent_during_hold: dict[int, bool] = field(default_factory=dict)


class PtyStream:
    """The master end of a pty with the socket calls the peer uses (HITL over serial)."""

    def __init__(self, fd: int, timeout_s: float = 30.0) -> None:
        self.fd = fd
        self.timeout_s = timeout_s

    def recv(self, n: int) -> bytes:
        ready, _, _ = select.select([self.fd], [], [], self.timeout_s)
        if not ready:
            raise TimeoutError
        try:
            return os.read(self.fd, n)
        except OSError:  # EIO: the simulator closed the slave end
            return b""

    def sendall(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self.fd, view) :]

    def close(self) -> None:
        os.close(self.fd)


class _Writer:
    def __init__(self, sock: "socket.socket | PtyStream") -> None:
        self.sock = sock

    def write(self, data: bytes) -> None:
        self.sock.sendall(data)


class Px4Peer:
    def __init__(
        self,
        port: int | None,
        armed: bool = False,
        outputs: Callable[[int], list[float]] | None = None,
        stream: "PtyStream | None" = None,
        hold: Callable[[int], float | None] | None = None,
        stamped: bool = True,
    ) -> None:
        if stream is not None:
            self.sock = stream
        else:
            assert port is not None
            self.sock = socket.create_connection(("127.0.0.1", port), timeout=30.0)
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = mavlink.MAVLink(_Writer(self.sock), PX4_SYSTEM_ID, PX4_COMPONENT_ID)
        self.armed = armed
        self.outputs = outputs or (lambda k: [0.0] * 16)
        self.log = PeerLog()
        self.closed_by_sim = False
        self.hold = hold or (lambda k: None)
        self.stamped = stamped

    def start(self) -> None:
        self.mav.heartbeat_send(
            mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_PX4, 0, 0, mavlink.MAV_STATE_STANDBY
        )
        self.mav.command_long_send(
            0, 0, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
            mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 5000, 0, 0, 0, 0, 0,
        )  # fmt: skip

    def answer(self, time_usec: int) -> None:
        controls = self.outputs(self.log.answers_sent) if self.armed else [0.0] * 16
        mode = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
        self.mav.hil_actuator_controls_send(time_usec if self.stamped else 0, controls, mode, 1)
        self.log.answers_sent += 1

    def run(self, sensors: int, timeout_s: float = 60.0) -> PeerLog:
        """Answer HIL_SENSOR until ``sensors`` of them came (or the simulator closed)."""
        deadline = time.monotonic() + timeout_s
        while len(self.log.sensor_time_usec) < sensors and time.monotonic() < deadline:
            if not self.pump():
                break
        return self.log

    def pump(self) -> bool:
        """Read once and handle it; False when the simulator closed the link."""
        try:
            data = self.sock.recv(65536)
        except TimeoutError:
            return True
        except ConnectionError:  # reset: the simulator closed with our answers unread
            data = b""
        if not data:
            self.closed_by_sim = True
            return False
        try:
            self._handle(data)
        except ConnectionError:
            self.closed_by_sim = True
            return False
        return True

    def _held(self, k: int, hold_s: float, more_read: bool) -> None:
        """Hold the answer to sensor k for hold_s [s]; note what the simulator sent meanwhile."""
        fd = self.sock.fd if isinstance(self.sock, PtyStream) else self.sock.fileno()
        start = time.monotonic()
        ready, _, _ = select.select([fd], [], [], hold_s)
        self.log.sent_during_hold[k] = more_read or bool(ready)
        time.sleep(max(0.0, hold_s - (time.monotonic() - start)))

    def _handle(self, data: bytes) -> None:
        messages = self.mav.parse_buffer(data) or []
        for i, msg in enumerate(messages):
            kind = msg.get_type()
            if kind == "HIL_SENSOR":
                log = self.log
                k = len(log.sensor_time_usec)
                log.sensor_time_usec.append(msg.time_usec)
                log.sensor_fields.append(msg.fields_updated)
                log.sensors.append(msg)
                log.lag_at_sensor.append(len(log.sensor_time_usec) - log.answers_sent)
                hold_s = self.hold(k)
                if hold_s is not None:
                    if math.isinf(hold_s):
                        continue  # never answered
                    more = any(m.get_type() == "HIL_SENSOR" for m in messages[i + 1 :])
                    self._held(k, hold_s, more)
                self.answer(msg.time_usec)
            elif kind == "HIL_GPS":
                self.log.gps.append(msg)
            elif kind == "HIL_STATE_QUATERNION":
                self.log.states.append(msg)
            elif kind == "COMMAND_ACK":
                self.log.acks.append(msg)

    def send_raw(self, data: bytes) -> None:
        self.sock.sendall(data)

    def close(self) -> None:
        self.sock.close()
