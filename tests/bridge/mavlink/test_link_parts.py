"""bridge.mavlink.link_parts.send_within: a peer that stops reading cannot block a link.

Real sockets (a connected pair over the kernel, small buffers): the write comes back
within its timeout with the bytes left unsent, whole when the peer reads, and an
OSError when the peer is gone. The PX4 client (``sitl autopilot``) ends with
StalledError on such a simulator instead of blocking forever (issue 13, defect 6 on
the client's side).
"""

import socket
import threading

import pytest

from bridge.mavlink.link_parts import send_within
from bridge.px4 import autopilot_client
from bridge.px4.autopilot_client import HilClient, StalledError

SMALL_BUFFER_BYTES = 4096
LOTS_BYTES = 8 * 1024 * 1024  # far more than the two buffers hold
TIMEOUT_S = 0.2


def pair() -> tuple[socket.socket, socket.socket]:
    a, b = socket.socketpair()
    for s in (a, b):
        s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SMALL_BUFFER_BYTES)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, SMALL_BUFFER_BYTES)
    return a, b


def test_a_peer_that_does_not_read_leaves_bytes_unsent_after_the_timeout():
    ours, theirs = pair()
    with ours, theirs:
        unsent = send_within(ours, b"x" * LOTS_BYTES, TIMEOUT_S)
        assert 0 < unsent < LOTS_BYTES


def test_a_reading_peer_takes_everything():
    ours, theirs = pair()
    received = bytearray()

    def read() -> None:
        while len(received) < LOTS_BYTES:
            chunk = theirs.recv(65536)
            if not chunk:
                return
            received.extend(chunk)

    reader = threading.Thread(target=read)
    reader.start()
    with ours, theirs:
        assert send_within(ours, b"y" * LOTS_BYTES, 10.0) == 0
        reader.join(timeout=10.0)
    assert len(received) == LOTS_BYTES


def test_a_closed_peer_is_an_oserror():
    ours, theirs = pair()
    theirs.close()
    with ours, pytest.raises(OSError):
        for _ in range(100):  # (the first write may still be taken by the kernel)
            send_within(ours, b"z" * 65536, TIMEOUT_S)


def test_the_client_stops_on_a_simulator_that_does_not_read(monkeypatch):
    monkeypatch.setattr(autopilot_client, "SEND_TIMEOUT_S", TIMEOUT_S)
    ours, theirs = pair()
    with ours, theirs:
        client = HilClient(ours, pilot=None)  # type: ignore[arg-type]  (the greeting only)
        with pytest.raises(StalledError, match="did not read"):
            for _ in range(100_000):  # heartbeats until the buffers are full
                client.start()
