"""ArduPilot's JSON SITL link: a UDP socket on 127.0.0.1:9002+10N (docs/PROTOCOL.md section 6).

ArduPilot sends a servo packet to this port every step from a socket of its own
with no fixed port; the reply goes back to the sender's address. The link knows no
physics: it receives servo packets (bridge.ardupilot.codec) and sends the bytes it
is given. Lockstep and pacing are the runner's (bridge.ardupilot.run).

One autopilot at a time: the first sender is the autopilot; datagrams from any
other address are counted (``refused``) and dropped while it lives. One that has
been silent for ``takeover_s`` (TAKEOVER_S) is gone (a waiting ArduPilot re-sends
its packet about every second: SIM_JSON.cpp recv_fdm), and the next sender takes
its place as a new autopilot. A datagram of the wrong size or magic is counted
(``wrong_size``, ``wrong_magic``) and dropped. Every read lands in one
preallocated buffer.
"""

import socket
import time
from dataclasses import dataclass

from bridge.ardupilot.codec import (
    MAGIC_16,
    MAGIC_32,
    PACKETS,
    BadPacketError,
    ServoPacket,
    decode_servo_packet,
)
from bridge.mavlink.link_parts import Counters

BASE_PORT = 9002  # ArduPilot instance N (-I N) sends to 9002 + 10 N
INSTANCE_PORT_STEP = 10
# Silent this long [s], an autopilot is gone (it re-sends every ~1 s while waiting).
TAKEOVER_S = 3.0
RECV_BYTES = 2048  # more than any servo packet: a longer datagram is seen whole and refused


@dataclass
class LinkStats(Counters):
    """Counters of one run."""

    packets: int = 0  # servo packets taken from the autopilot
    replies: int = 0
    repeated: int = 0  # a frame_count again: answered from the last reply, no step
    missed: int = 0  # frame_count jumps: frames never seen
    restarts: int = 0  # frame_count went down or a new autopilot: the vehicle reset
    wrong_size: int = 0
    wrong_magic: int = 0
    refused: int = 0  # datagrams from another address while an autopilot lives
    rejected_pwm: int = 0  # packets whose pulses were refused (previous controls held)
    autopilots: int = 0  # autopilots seen (the first and each takeover)


class ArduPilotLink:
    """The UDP end of ArduPilot's JSON link (see the module docstring)."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = BASE_PORT, takeover_s: float = TAKEOVER_S
    ) -> None:
        """Bind host:port (port 0: an ephemeral port, see ``port``)."""
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError:
            self._sock.close()
            raise
        self.host = host
        self.port: int = self._sock.getsockname()[1]
        self.takeover_s = takeover_s
        self.peer: tuple[str, int] | None = None  # the autopilot's address
        self.last_heard = -float("inf")  # time.monotonic() of its last packet
        self.stats = LinkStats()
        self._rx = bytearray(RECV_BYTES)
        self._view = memoryview(self._rx)
        self._timeout_s: float | None = None

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()

    def receive(self, timeout_s: float) -> tuple[ServoPacket, bool] | None:
        """The next servo packet from the autopilot within ``timeout_s`` [s], or None.

        Returns (packet, new): ``new`` is True for the first packet of a new
        autopilot (the first one, or one that took over from a silent one).
        Datagrams that are not the autopilot's servo packets are counted and dropped.
        """
        deadline = time.monotonic() + timeout_s
        sock, view = self._sock, self._view
        remaining = timeout_s
        while True:
            if self._timeout_s != remaining:
                sock.settimeout(max(remaining, 0.0))
                self._timeout_s = remaining
            try:
                size, address = sock.recvfrom_into(view)
            except TimeoutError:
                return None
            except ConnectionRefusedError:  # (an ICMP error of an earlier reply)
                size = -1
            now = time.monotonic()
            if size >= 0:
                got = self._take(view[:size], address, now)
                if got is not None:
                    return got
            remaining = deadline - now
            if remaining <= 0.0:
                return None

    def _take(
        self, data: memoryview, address: tuple[str, int], now: float
    ) -> tuple[ServoPacket, bool] | None:
        stats = self.stats
        try:
            packet = decode_servo_packet(data)
        except BadPacketError:
            if len(data) in PACKETS:
                stats.wrong_magic += 1
            else:
                stats.wrong_size += 1
            return None
        new = False
        if address != self.peer:
            if self.peer is not None and now - self.last_heard < self.takeover_s:
                stats.refused += 1
                return None
            self.peer = address
            stats.autopilots += 1
            new = True
        self.last_heard = now
        stats.packets += 1
        return packet, new

    def reply(self, data: bytes) -> None:
        """Send ``data`` (one JSON reply) to the autopilot; dropped if none is known."""
        if self.peer is None:
            return
        self.stats.replies += 1  # (counted first: the peer may read the stats once answered)
        try:
            self._sock.sendto(data, self.peer)
        except (BlockingIOError, ConnectionRefusedError):  # (UDP: lost like any datagram)
            self.stats.replies -= 1


__all__ = ["BASE_PORT", "INSTANCE_PORT_STEP", "MAGIC_16", "MAGIC_32", "ArduPilotLink", "LinkStats"]
