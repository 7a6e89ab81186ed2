"""Small parts the MAVLink links share (bridge.px4.link, autopilot_client, vehicle).

A link's counters with their one-line report, the file object pymavlink encodes
frames into, and the bounded write of a stream (``send_within``: a peer that stops
reading cannot freeze the simulator or the client).
"""

import math
import select
import socket
import time
from dataclasses import dataclass
from typing import Protocol


@dataclass
class Counters:
    """Base of a link's counters (dataclass fields of int); ``line()`` reports them all."""

    def line(self) -> str:
        """One ``name=value`` line of every counter."""
        return " ".join(f"{k}={v}" for k, v in vars(self).items())


class FrameBuffer:
    """The file pymavlink writes encoded frames to: kept in ``frames`` until sent."""

    def __init__(self) -> None:
        """Empty."""
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        """Keep one encoded frame."""
        self.frames.append(data)


class WritableStream(Protocol):
    """A byte stream a link writes to: a TCP socket or a serial port."""

    def fileno(self) -> int:
        """The descriptor poll() waits on."""
        ...

    def send(self, data: memoryview, flags: int = ...) -> int:
        """Write what fits now (``flags`` MSG_DONTWAIT: never block); the byte count."""
        ...


def writable(stream: WritableStream, timeout_s: float) -> bool:
    """Wait up to ``timeout_s`` [s] until ``stream`` can take more bytes; False: it cannot."""
    poller = select.poll()
    poller.register(stream.fileno(), select.POLLOUT)
    # poll's timeout is in ms, rounded up (never a busy wait on a sub-ms remainder)
    return bool(poller.poll(math.ceil(timeout_s * 1e3)))


def send_within(stream: WritableStream, data: bytes, timeout_s: float) -> int:
    """Write ``data`` to ``stream`` within ``timeout_s`` [s]; the bytes left unsent (0: all).

    One non-blocking ``send`` takes it all when the peer reads (the usual case: one
    system call); what is left is written as poll() says the stream can take more,
    until the deadline, which starts only once a write was not taken whole (a peer
    that is merely slow is not cut off). OSError when the stream broke.
    """
    view = memoryview(data)
    deadline = math.inf
    while True:
        try:
            sent = stream.send(view, socket.MSG_DONTWAIT)
        except BlockingIOError:  # (nothing fits now)
            sent = 0
        view = view[sent:]
        if not view:
            return 0
        if deadline == math.inf:
            deadline = time.monotonic() + timeout_s
        remaining = deadline - time.monotonic()
        if remaining <= 0.0 or not writable(stream, remaining):
            return len(view)
