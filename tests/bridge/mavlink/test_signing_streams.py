"""Replay protection per stream and lock-out without the key (bridge/mavlink/signing.py).

Real pymavlink peers on loopback UDP sockets talk to one signed ``udpin`` endpoint
(ephemeral ports). The MAVLink 2 signing rules (docs/PROTOCOL.md section 3) keep
the last timestamp per (link id, system id, component id) stream, whatever socket
a frame came from, and only a frame whose signature verifies may advance it.
"""

import hashlib
import socket
import time
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Endpoint
from bridge.mavlink.signing import Signer, SigningConfig, timestamp_now

KEY = hashlib.sha256(b"stream test key").digest()
OTHER_KEY = hashlib.sha256(b"not the key").digest()
WAIT_S = 5.0  # wall: against hangs, never a limit on speed
FAR_FUTURE_TICKS = 10**9  # 10 us ticks: about 2.8 h ahead of the wall clock
GCS_SYSID, GCS_COMPID = 255, 190
SILENT_S = 3600.0  # wall seconds of silence, past any peer timeout


def sign(mav: Any, key: bytes, link_id: int) -> None:
    """Sign ``mav``'s frames with ``key`` on ``link_id``, timestamps from the wall clock."""
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp_now()


class Station:
    """A pymavlink encoder on its own UDP socket (its own source port)."""

    def __init__(self, port: int, key: bytes | None, link_id: int = 1) -> None:
        """Sign with ``key`` (None: unsigned) as system 255, component 190."""
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = port
        self.mav = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        if key is not None:
            sign(self.mav, key, link_id)

    def frame(self, message: Any) -> bytes:
        """``message`` packed (signed if the station has a key)."""
        return bytes(message.pack(self.mav))

    def send(self, frame: bytes) -> None:
        """One datagram to the endpoint."""
        self.sock.sendto(frame, ("127.0.0.1", self.port))

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


def arm_command(station: Station) -> Any:
    return station.mav.command_long_encode(
        1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
    )


def heartbeat(station: Station) -> Any:
    return station.mav.heartbeat_encode(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
    )


def received(endpoint: Endpoint, count_before: int) -> list[Any]:
    """Poll until a frame is accepted or refused (the counters move); what was accepted."""
    deadline = time.monotonic() + WAIT_S
    out: list[Any] = []
    while time.monotonic() < deadline:
        out.extend(message for _, message in endpoint.poll())
        if out or endpoint.signature_rejected > count_before:
            return out
        time.sleep(0.005)
    raise AssertionError(f"nothing arrived within {WAIT_S} s")


def signed_endpoint() -> tuple[Endpoint, Signer]:
    signer = Signer(SigningConfig(KEY))
    return Endpoint("udpin:127.0.0.1:0", 1, 1, signer), signer


def port_of(endpoint: Endpoint) -> int:
    address = endpoint.local_address
    assert address is not None
    return address[1]


def test_a_captured_frame_replayed_from_another_port_is_refused():
    endpoint, signer = signed_endpoint()
    gcs = Station(port_of(endpoint), KEY)
    attacker = Station(port_of(endpoint), None)
    try:
        arm = gcs.frame(arm_command(gcs))
        gcs.send(arm)
        assert [m.get_type() for m in received(endpoint, 0)] == ["COMMAND_LONG"]
        attacker.send(arm)  # the same bytes from another UDP port
        assert received(endpoint, 0) == []
        assert endpoint.signature_rejected == 1 and signer.replayed == 1
        assert len(endpoint.peers) == 2
    finally:
        gcs.close()
        attacker.close()
        endpoint.close()


def test_a_replay_after_the_peer_was_forgotten_is_refused():
    endpoint, _ = signed_endpoint()
    gcs = Station(port_of(endpoint), KEY)
    try:
        arm = gcs.frame(arm_command(gcs))
        gcs.send(arm)
        assert len(received(endpoint, 0)) == 1
        (peer,) = endpoint.peers
        peer.last_heard_s -= SILENT_S  # as if silent that long
        endpoint.poll()
        assert endpoint.peers == []  # forgotten
        gcs.send(arm)  # back from the same port: a new peer, the same stream
        assert received(endpoint, 0) == []
        assert endpoint.signature_rejected == 1
    finally:
        gcs.close()
        endpoint.close()


def test_a_wrongly_signed_future_frame_does_not_lock_the_stream():
    endpoint, signer = signed_endpoint()
    gcs = Station(port_of(endpoint), KEY, link_id=1)
    spoofer = Station(port_of(endpoint), OTHER_KEY, link_id=1)  # the same stream, no key
    spoofer.mav.signing.timestamp = timestamp_now() + FAR_FUTURE_TICKS
    try:
        gcs.send(gcs.frame(heartbeat(gcs)))
        assert len(received(endpoint, 0)) == 1
        # from the station's own address (spoofed source) and from another port
        gcs.send(spoofer.frame(heartbeat(spoofer)))
        assert received(endpoint, 0) == []
        spoofer.send(spoofer.frame(heartbeat(spoofer)))
        assert received(endpoint, 1) == []
        assert endpoint.signature_rejected == 2 and signer.forged == 2
        assert signer.timestamp < timestamp_now() + FAR_FUTURE_TICKS  # not advanced either
        gcs.send(gcs.frame(arm_command(gcs)))  # the real station, timestamp of now
        assert [m.get_type() for m in received(endpoint, 2)] == ["COMMAND_LONG"]
    finally:
        gcs.close()
        spoofer.close()
        endpoint.close()


def test_streams_are_told_apart_by_link_system_and_component():
    endpoint, _ = signed_endpoint()
    first = Station(port_of(endpoint), KEY, link_id=1)
    second = Station(port_of(endpoint), KEY, link_id=2)
    second.mav.signing.timestamp = first.mav.signing.timestamp  # the same timestamps
    try:
        first.send(first.frame(heartbeat(first)))
        assert len(received(endpoint, 0)) == 1
        second.send(second.frame(heartbeat(second)))  # another link id: its own stream
        assert len(received(endpoint, 0)) == 1
        stale = first.frame(heartbeat(first))
        first.send(first.frame(heartbeat(first)))  # newer first
        assert len(received(endpoint, 0)) == 1
        first.send(stale)  # older than the last of its stream
        assert received(endpoint, 0) == []
        assert endpoint.signature_rejected == 1
    finally:
        first.close()
        second.close()
        endpoint.close()
