"""bridge.ardupilot.codec: servo packets, JSON replies as ArduPilot's parser reads them."""

import json
import math

import numpy as np
import pytest
from ardupilot_peer import ArduPilotPeer, parse_sensors

from bridge.ardupilot.codec import (
    LATLON_TO_M,
    BadPacketError,
    Origin,
    decode_servo_packet,
    encode_reply,
    encode_servo_packet,
)
from bridge.px4.run import FlyRequest, build_world
from sitl.profile.aircraft import load_aircraft


def test_servo_packets_of_16_and_32_outputs_decode() -> None:
    pwm16 = tuple(1000 + 10 * k for k in range(16))
    packet = encode_servo_packet(7, pwm16, 1200)
    assert len(packet) == 40
    assert packet[:2] == (18458).to_bytes(2, "little")
    assert decode_servo_packet(packet) == (1200, 7, pwm16)
    pwm32 = tuple(1100 + k for k in range(32))
    packet = encode_servo_packet(2**32 - 1, pwm32, 400)
    assert len(packet) == 72
    assert decode_servo_packet(packet) == (400, 2**32 - 1, pwm32)


@pytest.mark.parametrize("size", [0, 8, 39, 41, 71, 73, 200])
def test_wrong_sizes_are_refused(size: int) -> None:
    with pytest.raises(BadPacketError, match="40 or 72"):
        decode_servo_packet(bytes(size))


def test_wrong_magic_is_refused() -> None:
    good = bytearray(encode_servo_packet(1, (1500,) * 16))
    good[0] ^= 1
    with pytest.raises(BadPacketError, match="magic"):
        decode_servo_packet(bytes(good))
    # the 32-output magic in a 40-byte packet is as wrong
    wrong = bytearray(good)
    wrong[:2] = (29569).to_bytes(2, "little")
    with pytest.raises(BadPacketError, match="magic"):
        decode_servo_packet(bytes(wrong))


def test_origin_matches_arduplots_location_offset() -> None:
    """Location::offset of our north/east gives our latitude and longitude back."""
    origin = Origin(35.1452, -106.7953, 1779.0)
    lat, lon = 35.1452 + 0.02, -106.7953 - 0.03
    north, east, down = origin.ned(lat, lon, 1779.0 + 300.0)
    assert down == pytest.approx(-300.0)
    # Location::offset_latlng: dlat = north / LATLON_TO_M,
    # dlng = east / LATLON_TO_M / cos(lat + dlat / 2)
    dlat_e7 = north / LATLON_TO_M
    lat_back = 35.1452 + dlat_e7 * 1e-7
    scale = math.cos(math.radians(35.1452 + 0.5 * dlat_e7 * 1e-7))
    lon_back = -106.7953 + east / LATLON_TO_M / scale * 1e-7
    assert lat_back == pytest.approx(lat, abs=1e-9)
    assert lon_back == pytest.approx(lon, abs=1e-9)  # (1e-9 deg: 0.1 mm)
    assert north == pytest.approx(2226.4, abs=0.1)  # 0.02 deg of latitude on ArduPilot's sphere


def _truth():
    world, _ = build_world(FlyRequest(aircraft=load_aircraft("c172"), air_start=True))
    return world.simulation.truth()


def test_reply_is_compact_json_between_newlines_with_our_truth() -> None:
    truth = _truth()
    origin = Origin(35.1452, -106.7953, 1779.0)
    reply = encode_reply(truth, origin)
    assert reply.startswith(b"\n{") and reply.endswith(b"}\n")
    assert b" " not in reply
    parsed = json.loads(reply)  # valid JSON too
    assert parsed["timestamp"] == truth.time_s
    # 9 digits: the same float32 ArduPilot reads; the position (a double there) to 12
    for got, want in [
        (parsed["imu"]["gyro"], truth.angular_rate_body_radps),
        (parsed["imu"]["accel_body"], truth.specific_force_body_mps2),
        (parsed["velocity"], truth.velocity_ned_mps),
        (parsed["quaternion"], truth.quaternion),
    ]:
        assert np.array(got, np.float32).tolist() == np.array(want, np.float32).tolist()
    assert parsed["position"] == pytest.approx(
        list(origin.ned(truth.lat_deg, truth.lon_deg, truth.alt_msl_m)), rel=1e-11, abs=1e-9
    )
    assert parsed["position"][2] == pytest.approx(-300.0, abs=1.0)  # air start 300 m up
    # true airspeed: ArduPilot's SITL sensor divides it by EAS2TAS (codec docstring)
    assert parsed["airspeed"] == pytest.approx(truth.true_airspeed_mps, rel=1e-8)


def test_arduplots_parser_reads_every_field_of_the_reply() -> None:
    truth = _truth()
    state = parse_sensors(encode_reply(truth, Origin(35.1452, -106.7953, 1779.0)).decode().strip())
    assert state is not None
    assert state["timestamp"] == truth.time_s
    assert state["imu.gyro"] == pytest.approx(truth.angular_rate_body_radps)
    assert state["imu.accel_body"] == pytest.approx(truth.specific_force_body_mps2)
    assert state["quaternion"] == pytest.approx(truth.quaternion)
    assert state["airspeed"] > 30.0


def test_the_peer_has_the_pitfalls_of_arduplots_parser() -> None:
    """A space after a colon fails every vector; no newline before: the first reply is lost."""
    truth = _truth()
    reply = encode_reply(truth, Origin(35.1452, -106.7953, 1779.0))
    obj = json.loads(reply)
    spaced = json.dumps(obj)  # (", " and ": ": Python's default separators)
    assert parse_sensors(spaced) is None
    compact = json.dumps(obj, separators=(",", ":"))
    assert parse_sensors(compact) is not None
    peer = ArduPilotPeer(port=9)  # (nothing is sent: its buffer only)
    try:
        assert peer.feed(compact.encode() + b"\n") is None  # first reply: no NUL before it
        assert peer.feed(compact.encode() + b"\n") is not None  # the previous NUL serves
        peer.restart()
        assert peer.feed(reply) is not None  # ours: a newline before, first one parsed
    finally:
        peer.close()
