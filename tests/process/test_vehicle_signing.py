"""MAVLink 2 signing on the vehicle's links (bridge/mavlink/signing.py, docs/PROTOCOL.md 3).

A real pymavlink ground station with the key talks to a signed vehicle over
loopback UDP and gets signed answers; one without the key, one with another key and
a replayed frame are refused and counted, never obeyed; RADIO_STATUS passes
unsigned; the timestamp survives a restart. MAVProxy's own passphrase-to-key gives
the same key as ours.
"""

import hashlib
import socket
import time

import pytest
from MAVProxy.modules.mavproxy_signing import SigningModule
from pymavlink import mavutil
from vehicle_harness import Gcs, VehicleHarness

from bridge.mavlink.link_policy import DEFAULT_MAX_PEERS
from bridge.mavlink.signing import (
    KEY_BYTES,
    Signer,
    SigningConfig,
    SigningKeyError,
    key_from_text,
    timestamp_now,
)

M = mavutil.mavlink
PASSPHRASE = "correct horse battery staple"
KEY = hashlib.sha256(PASSPHRASE.encode()).digest()
OTHER_KEY = hashlib.sha256(b"another passphrase").digest()
WAIT_S = 10.0
AUTOPILOT_VERSION = M.MAVLINK_MSG_ID_AUTOPILOT_VERSION


def wait_for(condition, what: str, timeout_s: float = WAIT_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.01)
    raise AssertionError(f"no {what} within {timeout_s} s")


def signed_gcs(port: int, key: bytes, link_id: int = 1) -> Gcs:
    gcs = Gcs(port)
    gcs.master.setup_signing(key, sign_outgoing=True, link_id=link_id)
    gcs.beat()
    return gcs


def test_keys_from_hex_and_passphrases_match_mavproxy(tmp_path):
    assert key_from_text(KEY.hex()) == KEY
    assert key_from_text(f"  {KEY.hex().upper()}\n") == KEY
    assert key_from_text(PASSPHRASE) == KEY
    assert key_from_text(PASSPHRASE) == SigningModule.passphrase_to_key(None, PASSPHRASE)
    assert key_from_text("z" * 64) == hashlib.sha256(b"z" * 64).digest()  # 64, not hex
    with pytest.raises(SigningKeyError, match="empty"):
        key_from_text(" \n")
    with pytest.raises(SigningKeyError, match=f"{KEY_BYTES} bytes, not 5"):
        SigningConfig(b"short")
    with pytest.raises(ValueError, match="no such message NOT_A_MESSAGE"):
        SigningConfig(KEY, allow_unsigned=frozenset({"NOT_A_MESSAGE"}))
    key_file = tmp_path / "key"
    key_file.write_text(PASSPHRASE + "\n")
    config = SigningConfig.from_file(key_file)
    assert config.key == KEY and config.timestamp_path == tmp_path / "key.timestamp"
    assert KEY.hex() not in repr(config) and str(KEY) not in repr(config)
    with pytest.raises(SigningKeyError, match="signing key file"):
        SigningConfig.from_file(tmp_path / "missing")


def test_only_signed_frames_are_obeyed_and_answers_are_signed(tmp_path):
    config = SigningConfig(KEY, timestamp_path=tmp_path / "ts")
    with VehicleHarness(signing=config) as harness:
        stats = harness.vehicle.stats
        gcs = signed_gcs(harness.port, KEY)
        try:
            ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, AUTOPILOT_VERSION)
            assert ack.result == M.MAV_RESULT_ACCEPTED
            version = gcs.wait("AUTOPILOT_VERSION")
            heartbeat = gcs.wait("HEARTBEAT")
            # every frame we heard passed the key's check (pymavlink drops the rest)
            assert ack._signed and version._signed and heartbeat._signed
            assert gcs.mav.signing.goodsig_count >= 3 and gcs.mav.signing.badsig_count == 0
            commands = stats.commands

            strangers = [Gcs(harness.port), signed_gcs(harness.port, OTHER_KEY, link_id=2)]
            for stranger in strangers:
                stranger.mav.command_long_send(
                    1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
                )
            # each stranger sent a heartbeat and a command: four frames refused
            wait_for(lambda: stats.signature_rejected >= 4, "4 refused frames")
            assert stats.commands == commands
            for stranger in strangers:
                stranger.close()

            # a signed frame sent again: its timestamp is not newer, so it is refused
            frame = gcs.mav.command_long_encode(
                1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
            ).pack(gcs.mav)
            rejected = stats.signature_rejected
            gcs.master.write(frame)
            wait_for(lambda: stats.commands == commands + 1, "the signed command")
            gcs.master.write(frame)  # the replay
            wait_for(lambda: stats.signature_rejected == rejected + 1, "the replay refused")
            assert stats.commands == commands + 1

            # a radio's RADIO_STATUS is allowed unsigned
            radio = Gcs(harness.port)
            received = stats.received
            rejected = stats.signature_rejected
            radio.mav.radio_status_send(200, 190, 100, 90, 80, 0, 0)
            wait_for(lambda: stats.received > received, "RADIO_STATUS accepted")
            radio.close()
            assert stats.signature_rejected == rejected + 1  # (its heartbeat, not the status)
        finally:
            gcs.close()
    saved = int(config.timestamp_path.read_text())
    assert saved >= gcs.mav.signing.stream_timestamps[(0, 1, 1)]  # what the vehicle signed with
    assert saved > timestamp_now() - 60 * 100_000  # (10 us ticks: within the last minute)


def test_the_timestamp_never_goes_back_across_restarts(tmp_path):
    path = tmp_path / "ts"
    future = timestamp_now() + 10**9  # about 2.8 h ahead of the wall clock
    path.write_text(f"{future}\n")
    signer = Signer(SigningConfig(KEY, timestamp_path=path))
    assert signer.timestamp == future + 1
    mav = M.MAVLink(None, 1, 1)
    signer.attach(mav)
    mav.heartbeat_encode(1, 3, 0, 0, 0).pack(mav)  # each signed frame advances it by one
    assert mav.signing.timestamp == future + 2
    signer.detach(mav)
    signer.save()
    assert int(path.read_text()) == future + 2
    path.write_text("garbage")
    with pytest.raises(SigningKeyError, match="signing timestamp file"):
        Signer(SigningConfig(KEY, timestamp_path=path))


def raw_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(WAIT_S)
    return sock


def test_a_captured_arm_replayed_from_another_port_does_not_arm(tmp_path):
    """Issue 13 defect 1: the stream's last timestamp holds across sockets."""
    config = SigningConfig(KEY, timestamp_path=tmp_path / "ts")
    with VehicleHarness(runway=True, signing=config) as harness:
        gcs = signed_gcs(harness.port, KEY)
        attacker = raw_socket()
        try:
            gcs.wait("HEARTBEAT")
            arm = gcs.mav.command_long_encode(
                1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
            ).pack(gcs.mav)
            gcs.master.write(arm)  # captured on the way
            assert gcs.wait("COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
            assert harness.loop.autopilot.armed
            ack = gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
            assert ack.result == M.MAV_RESULT_ACCEPTED
            wait_for(lambda: not harness.loop.autopilot.armed, "disarmed")
            rejected = harness.vehicle.stats.signature_rejected
            attacker.sendto(bytes(arm), ("127.0.0.1", harness.port))
            wait_for(
                lambda: harness.vehicle.stats.signature_rejected > rejected, "the replay refused"
            )
            assert not harness.loop.autopilot.armed
        finally:
            gcs.close()
            attacker.close()


def test_a_peer_that_never_signed_is_sent_nothing(tmp_path):
    """Issue 13 defect 10: with signing on, telemetry goes only to peers that signed."""
    config = SigningConfig(KEY, timestamp_path=tmp_path / "ts")
    with VehicleHarness(signing=config) as harness:
        gcs = signed_gcs(harness.port, KEY)
        stranger = raw_socket()
        stranger_mav = M.MAVLink(None, 250, 190)
        try:
            gcs.wait("GLOBAL_POSITION_INT")
            stranger.sendto(
                bytes(stranger_mav.heartbeat_encode(M.MAV_TYPE_GCS, 0, 0, 0, 0).pack(stranger_mav)),
                ("127.0.0.1", harness.port),
            )
            wait_for(lambda: len(harness.vehicle.peers) == 2, "the stranger as a peer")
            for _ in range(3):  # three heartbeats to the signed station: seconds of streams
                gcs.wait("HEARTBEAT", since=None)
            stranger.setblocking(False)
            with pytest.raises(BlockingIOError):
                stranger.recvfrom(65536)
        finally:
            gcs.close()
            stranger.close()


def test_a_listening_link_takes_a_bounded_number_of_peers():
    """Issue 13 defect 10: one datagram from each of many ports does not make as many peers."""
    many = 40
    with VehicleHarness() as harness:
        sockets = [raw_socket() for _ in range(many)]
        mav = M.MAVLink(None, 250, 190)
        try:
            for sock in sockets:
                frame = mav.heartbeat_encode(M.MAV_TYPE_GCS, 0, 0, 0, 0).pack(mav)
                sock.sendto(bytes(frame), ("127.0.0.1", harness.port))
            endpoint = harness.vehicle.endpoints[0]
            wait_for(lambda: endpoint.connections + endpoint.refused >= many, "every datagram")
            assert len(harness.vehicle.peers) == DEFAULT_MAX_PEERS < many
            assert endpoint.refused == many - DEFAULT_MAX_PEERS
        finally:
            for sock in sockets:
                sock.close()
