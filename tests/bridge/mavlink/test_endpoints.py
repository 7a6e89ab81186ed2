"""Who may join a vehicle's link and where its sockets bind (bridge/mavlink/endpoints.py).

Real pymavlink peers on loopback UDP sockets (ephemeral ports): ``udpout`` to a
name resolves it first and binds loopback for a loopback destination (issue 13
defect 9); a listening link takes at most ``max_peers`` peers, forgets the silent
ones, and with signing on streams only to those that signed (defect 10).
"""

import hashlib
import socket
import time
from types import SimpleNamespace

import pytest

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Endpoint, exposure, open_endpoints
from bridge.mavlink.link_policy import DEFAULT_MAX_PEERS, LinkPolicy, source_address
from bridge.mavlink.signing import Signer, SigningConfig, timestamp_now

KEY = hashlib.sha256(b"endpoint test key").digest()
WAIT_S = 5.0  # wall: against hangs, never a limit on speed
SILENT_S = 3600.0  # wall seconds of silence, past any peer timeout


def udp_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    return sock


def heartbeat_frame(mav: mavlink.MAVLink) -> bytes:
    return bytes(mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, 0, 0, 0, 0).pack(mav))


def poll_until(endpoint: Endpoint, condition, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        endpoint.poll()
        if condition():
            return
        time.sleep(0.005)
    raise AssertionError(f"no {what} within {WAIT_S} s")


def test_udpout_to_localhost_resolves_and_binds_loopback():
    station = udp_socket()
    port = station.getsockname()[1]
    endpoint = Endpoint(f"udpout:localhost:{port}", 1, 1)
    try:
        address = endpoint.local_address
        assert address is not None and address[0] == "127.0.0.1"
        assert endpoint.peers[0].address == ("127.0.0.1", port)  # the name resolved
        assert exposure(endpoint) is None
        endpoint.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
        station.settimeout(WAIT_S)
        _, sender = station.recvfrom(65536)
        assert sender == address
        # the station answers from the port the vehicle sends to: the same peer
        station.sendto(heartbeat_frame(mavlink.MAVLink(None, 255, 190)), address)
        poll_until(endpoint, lambda: endpoint.peers[0].received == 1, "the answer")
        assert len(endpoint.peers) == 1
    finally:
        endpoint.close()
        station.close()


def test_the_source_of_udpout_is_loopback_or_an_explicit_bind():
    assert source_address("127.0.0.1", "127.0.0.1") == "127.0.0.1"
    assert source_address("127.0.1.1", "0.0.0.0") == "127.0.0.1"  # loopback stays loopback
    assert source_address("192.0.2.7", "0.0.0.0") == "0.0.0.0"
    assert source_address("192.0.2.7", "192.0.2.1") == "192.0.2.1"
    with pytest.raises(ValueError, match=r"beyond loopback.*--bind"):
        source_address("192.0.2.7", "127.0.0.1")


def test_udpout_beyond_loopback_needs_an_explicit_bind():
    with pytest.raises(ValueError, match=r"udpout:192\.0\.2\.7:14550.*--bind"):
        open_endpoints(["udpout:192.0.2.7:14550"], 1, 1)
    with pytest.raises(ValueError, match=r"no-such-host\.invalid.*does not resolve"):
        open_endpoints(["udpout:no-such-host.invalid:14550"], 1, 1)


def test_a_link_beyond_loopback_is_said():
    endpoint = Endpoint("udpin:127.0.0.1:0", 1, 1)
    try:
        assert exposure(endpoint) is None
    finally:
        endpoint.close()
    # (a socket on every interface is not bound here: the line from its address alone)
    every = SimpleNamespace(
        url="udpin:0.0.0.0:14550",
        local_address=("0.0.0.0", 14550),
        signer=None,
        policy=LinkPolicy(),
    )
    line = exposure(every)  # type: ignore[arg-type]
    assert line is not None and "every interface port 14550" in line and "anyone" in line


def test_peers_per_link_are_capped_and_the_silent_forgotten():
    endpoint = Endpoint("udpin:127.0.0.1:0", 1, 1, policy=LinkPolicy(max_peers=3))
    address = endpoint.local_address
    assert address is not None
    stations = [udp_socket() for _ in range(5)]
    mav = mavlink.MAVLink(None, 255, 190)
    try:
        for station in stations:
            station.sendto(heartbeat_frame(mav), address)
        poll_until(endpoint, lambda: endpoint.refused == 2, "two refused")
        assert len(endpoint.peers) == 3 and endpoint.connections == 3
        for peer in endpoint.peers:
            peer.last_heard_s -= SILENT_S
        stations[4].sendto(heartbeat_frame(mav), address)
        poll_until(endpoint, lambda: endpoint.connections == 4, "the newcomer")
        assert [p.address[1] for p in endpoint.peers] == [stations[4].getsockname()[1]]
    finally:
        endpoint.close()
        for station in stations:
            station.close()
    assert DEFAULT_MAX_PEERS == LinkPolicy().max_peers >= 2  # room for a GCS and an SDK


def test_with_signing_a_signed_peer_takes_the_place_of_one_that_never_signed():
    signer = Signer(SigningConfig(KEY))
    endpoint = Endpoint("udpin:127.0.0.1:0", 1, 1, signer, LinkPolicy(max_peers=2))
    address = endpoint.local_address
    assert address is not None
    strangers = [udp_socket() for _ in range(2)]
    gcs = udp_socket()
    try:
        for stranger in strangers:
            stranger.sendto(heartbeat_frame(mavlink.MAVLink(None, 250, 190)), address)
        poll_until(endpoint, lambda: len(endpoint.peers) == 2, "two strangers")
        assert endpoint.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)) == 0
        signed = mavlink.MAVLink(None, 255, 190)
        signed.signing.secret_key = KEY
        signed.signing.sign_outgoing = True
        signed.signing.link_id = 1
        signed.signing.timestamp = timestamp_now()
        gcs.sendto(heartbeat_frame(signed), address)
        poll_until(endpoint, lambda: any(p.verified for p in endpoint.peers), "the signed peer")
        assert len(endpoint.peers) == 2 and endpoint.refused == 0  # a stranger made room
        assert endpoint.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)) == 1
        gcs.settimeout(WAIT_S)
        assert gcs.recvfrom(65536)[1] == address
        for stranger in strangers:  # the one still a peer was sent nothing
            stranger.setblocking(False)
            with pytest.raises(BlockingIOError):
                stranger.recvfrom(65536)
    finally:
        endpoint.close()
        gcs.close()
        for stranger in strangers:
            stranger.close()
