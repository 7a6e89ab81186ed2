"""A peer that speaks ArduPilot's side of the JSON SITL link, byte for byte.

What ArduPilot's libraries/SITL/SIM_JSON.cpp does (master of 2025-07), in Python:

- ``output_servos``: a servo packet (``<HHI16H``, magic 18458, 40 bytes; or
  ``<HHI32H``, magic 29569, 72 bytes) from a UDP socket with no fixed port to the
  physics' port;
- ``recv_fdm``'s buffer: every datagram appended to one buffer, each newline made a
  NUL; the text between the last two NULs parsed, and the buffer kept from the
  last NUL on. A reply without a newline before it therefore parses only once a
  NUL precedes it (the first reply is lost);
- ``parse_sensors``: for each key of the key table, ``strstr`` for its section and
  then its key, the value read two characters after the key (past '":'); vectors
  with sscanf's ``"[%f, %f, %f]"`` ('[' at once, no space before a comma, any
  whitespace after it), numbers with atof. Missing required keys (timestamp, gyro,
  accel_body, velocity) make the whole reply unparsed; one of attitude and
  quaternion is needed;
- the lockstep: the frame_count rises by one per parsed reply; without a parsed
  reply within a second the same frame is sent again.

``restart()`` is a new ArduPilot: a new socket (a new source port) counting from 0.
"""

import math
import re
import socket
import struct
import time
from dataclasses import dataclass, field

MAGIC_16, MAGIC_32 = 18458, 29569
PACKET_16, PACKET_32 = struct.Struct("<HHI16H"), struct.Struct("<HHI32H")
RESEND_S = 1.0  # SIM_JSON.cpp: "resending servos" after 1000 ms without a reply
UDP_TIMEOUT_S = 0.1  # its UDP_TIMEOUT_MS
# (section, key, kind, required): SIM_JSON.h's keytable, in its order
KEYTABLE = (
    ("", "timestamp", "double", True),
    ("", "latitude", "double", False),
    ("", "longitude", "double", False),
    ("", "altitude", "double", False),
    ("imu", "gyro", "vector3", True),
    ("imu", "accel_body", "vector3", True),
    ("", "position", "vector3", False),
    ("", "attitude", "vector3", False),
    ("", "quaternion", "quaternion", False),
    ("", "velocity", "vector3", True),
    *(("", f"rng_{k}", "float", False) for k in range(1, 7)),
    ("", "velocity_wind", "vector3", False),
    ("windvane", "direction", "float", False),
    ("windvane", "speed", "float", False),
    ("", "airspeed", "float", False),
    ("", "no_time_sync", "bool", False),
    ("", "no_lockstep", "bool", False),
    *(("rc", f"rc_{k}", "float", False) for k in range(1, 13)),
    ("battery", "voltage", "float", False),
    ("battery", "current", "float", False),
)
_NUMBER = r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:inf|nan)[a-z]*)"
# sscanf "[%f, %f, %f]": '[' at once; %f skips whitespace; ',' right after the number;
# the format's space takes any whitespace (or none)
_VECTOR3 = re.compile(r"\[" + _NUMBER + r",\s*" + _NUMBER + r",\s*" + _NUMBER, re.IGNORECASE)
_VECTOR4 = re.compile(
    r"\[" + _NUMBER + r",\s*" + _NUMBER + r",\s*" + _NUMBER + r",\s*" + _NUMBER, re.IGNORECASE
)
_ATOF = re.compile(_NUMBER, re.IGNORECASE)


def _atof(text: str) -> float:
    m = _ATOF.match(text)
    return float(m.group(1)) if m else 0.0


def parse_sensors(text: str) -> dict[str, object] | None:
    """SIM_JSON.cpp parse_sensors on one NUL-terminated line: the values found, or None.

    None when a required key is missing (its "Did not contain all mandatory
    fields"), when a vector fails to parse or when neither attitude nor quaternion
    came. Keys are "section.key" for a section, else "key".
    """
    found: dict[str, object] = {}
    for section, key, kind, required in KEYTABLE:
        p = text.find(section)
        if p < 0:
            if required:
                return None
            continue
        p += len(section) + 1
        k = text.find(key, p)
        if k < 0:
            if required:
                return None
            continue
        value_at = text[k + len(key) + 2 :]
        name = f"{section}.{key}" if section else key
        if kind in ("vector3", "quaternion"):
            m = (_VECTOR3 if kind == "vector3" else _VECTOR4).match(value_at)
            if m is None:
                return None  # ("Failed to parse Vector3f": what was found so far is kept)
            found[name] = tuple(float(g) for g in m.groups())
        elif kind == "bool":
            found[name] = _atof(value_at) != 0.0
        else:
            found[name] = _atof(value_at)
    if "attitude" not in found and "quaternion" not in found:
        return None
    return found


@dataclass
class PeerLog:
    sent: list[tuple[int, tuple[int, ...]]] = field(default_factory=list)  # (frame, pwm)
    states: list[dict[str, object]] = field(default_factory=list)
    resends: int = 0
    unparsed: int = 0  # datagrams that gave no parsed reply


class ArduPilotPeer:
    """ArduPilot's side of the link to ``port`` on ``host`` (module docstring)."""

    def __init__(self, port: int, host: str = "127.0.0.1", channels: int = 16) -> None:
        if channels not in (16, 32):
            raise ValueError("16 or 32 channels")
        self.address = (host, port)
        self.channels = channels
        self.frame_rate_hz = 1200  # SIM_RATE_HZ's default
        self.log = PeerLog()
        self._open()

    def _open(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.frame_count = 0
        self.buffer = b""

    def close(self) -> None:
        self.sock.close()

    def restart(self) -> None:
        """A new ArduPilot: a new socket (new source port), frames from 0."""
        self.sock.close()
        self._open()

    def packet(self, pwm: tuple[int, ...], frame_count: int | None = None) -> bytes:
        count = self.frame_count if frame_count is None else frame_count
        if self.channels == 16:
            return PACKET_16.pack(MAGIC_16, self.frame_rate_hz, count, *pwm)
        return PACKET_32.pack(MAGIC_32, self.frame_rate_hz, count, *pwm)

    def send(self, pwm: tuple[int, ...], frame_count: int | None = None) -> None:
        """output_servos: one packet of the current (or a given) frame count."""
        if len(pwm) != self.channels:
            raise ValueError(f"{self.channels} pulses needed")
        self.sock.sendto(self.packet(pwm, frame_count), self.address)
        self.log.sent.append((self.frame_count if frame_count is None else frame_count, pwm))

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.address)

    def feed(self, data: bytes) -> dict[str, object] | None:
        """recv_fdm's buffer handling of one datagram: the parsed state, or None."""
        self.buffer += data.replace(b"\n", b"\0")
        p2 = self.buffer.rfind(b"\0")
        if p2 <= 0:  # (none, or at the start of the buffer)
            return None
        p1 = self.buffer.rfind(b"\0", 0, p2)
        if p1 < 0:
            return None
        state = parse_sensors(self.buffer[p1 + 1 : p2].decode("ascii", "replace"))
        if state is None:
            return None
        self.buffer = self.buffer[p2:]
        return state

    def receive(self, timeout_s: float) -> dict[str, object] | None:
        """The next parsed state within ``timeout_s`` [s] (datagrams that parse to none dropped)."""
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self.sock.settimeout(min(remaining, UDP_TIMEOUT_S))
            try:
                data = self.sock.recv(65000)
            except TimeoutError:
                continue
            state = self.feed(data)
            if state is not None:
                return state
            self.log.unparsed += 1

    def step(self, pwm: tuple[int, ...], timeout_s: float = 10.0) -> dict[str, object]:
        """One lockstep frame: send, wait for a parsed reply (resending each second), count up."""
        deadline = time.monotonic() + timeout_s
        self.send(pwm)
        while True:
            state = self.receive(min(RESEND_S, max(0.0, deadline - time.monotonic())))
            if state is not None:
                self.frame_count += 1
                self.log.states.append(state)
                return state
            if time.monotonic() >= deadline:
                raise TimeoutError(f"no parsed reply to frame {self.frame_count}")
            self.log.resends += 1
            self.send(pwm)


def neutral(channels: int = 16, throttle_us: int = 1000) -> tuple[int, ...]:
    """ArduPlane's outputs at rest: surfaces at 1500 us, throttle closed, the rest 0."""
    pwm = [0] * channels
    pwm[0] = pwm[1] = pwm[3] = 1500
    pwm[2] = throttle_us
    return tuple(pwm)


def norm(v: tuple[float, ...]) -> float:
    return math.sqrt(sum(x * x for x in v))
