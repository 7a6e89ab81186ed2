"""bridge.hil_codec frames the HIL messages byte for byte as pymavlink does, and parses
HIL_ACTUATOR_CONTROLS as pymavlink does (or declines, leaving the bytes to pymavlink)."""

import os
import random

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.generator.mavcrc import x25crc

from bridge import hil_codec
from bridge.hil_messages import SensorLatch, hil_gps, hil_sensor, hil_state_quaternion
from bridge.px4_run import FlyRequest, build_world
from sitl.aircraft import load_aircraft
from sitl.sensors import GpsReading


class _Sink:
    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.frames.append(bytes(data))


def _pair(system: int = 1, component: int = 51) -> tuple[mavlink.MAVLink, _Sink]:
    sink = _Sink()
    return mavlink.MAVLink(sink, srcSystem=system, srcComponent=component), sink


def test_crc_is_pymavlinks_x25_for_any_bytes_and_extra():
    rng = random.Random(7)
    for n in range(300):
        data = bytes(rng.randrange(256) for _ in range(n % 140))
        extra = rng.randrange(256)
        expected = x25crc(data)
        expected.accumulate(bytes((extra,)))
        assert hil_codec.crc16_mcrf4xx(data, extra) == expected.crc


def _flight_fields(seconds: float = 3.0):
    """Every message's fields along a few seconds of a real air-start flight."""
    world, controls = build_world(FlyRequest(aircraft=load_aircraft("c172"), air_start=True))
    latch = SensorLatch()
    for _ in range(round(seconds / 0.004)):
        readings = world.step(controls)
        latch.update(readings)
        yield hil_codec.HIL_SENSOR, hil_sensor(world.time_s, latch)
        yield hil_codec.HIL_STATE_QUATERNION, hil_state_quaternion(world.simulation.truth())
        for reading in readings:
            if isinstance(reading, GpsReading):
                yield hil_codec.HIL_GPS, hil_gps(world.time_s, reading)


SEND = {
    "HIL_SENSOR": "hil_sensor_send",
    "HIL_GPS": "hil_gps_send",
    "HIL_STATE_QUATERNION": "hil_state_quaternion_send",
}


def test_frames_are_byte_for_byte_pymavlinks_with_the_same_sequence_and_counters():
    ours, _ = _pair()
    theirs, sink = _pair()
    n = 0
    for layout, fields in _flight_fields():
        frame = hil_codec.encode(ours, layout, fields)
        getattr(theirs, SEND[layout.name])(**fields)
        assert frame == sink.frames[-1], layout.name
        n += 1
    assert n > 1000 and ours.seq == theirs.seq  # (the sequence wrapped several times)
    assert ours.total_packets_sent == theirs.total_packets_sent
    assert ours.total_bytes_sent == theirs.total_bytes_sent


def test_all_zero_payload_keeps_one_byte_as_pymavlink():
    fields = dict.fromkeys(hil_codec.HIL_GPS.fields, 0)
    ours, _ = _pair()
    theirs, sink = _pair()
    frame = hil_codec.encode(ours, hil_codec.HIL_GPS, fields)
    theirs.hil_gps_send(**fields)
    assert frame == sink.frames[-1] and frame[1] == 1


def _answers(controls_list, mode=128, flags=1):
    px4, sink = _pair(1, 1)
    for i, controls in enumerate(controls_list):
        px4.hil_actuator_controls_send(1000 * i, controls, mode, flags)
    return b"".join(sink.frames)


def test_actuator_controls_parsed_as_pymavlink_parses_them():
    rng = random.Random(3)
    batches = [[[rng.uniform(-1, 1) for _ in range(16)] for _ in range(k)] for k in (1, 2, 5)]
    batches.append([[0.0] * 16])  # all-zero controls: a payload stripped to a few bytes
    for batch in batches:
        data = _answers(batch)
        ours = hil_codec.actuator_controls_frames(data)
        reader, _ = _pair(9, 9)
        theirs = reader.parse_buffer(data)
        assert ours is not None and len(ours) == len(theirs) == len(batch)
        for values, message in zip(ours, theirs, strict=True):
            assert hil_codec.controls_of(values) == tuple(message.controls)
            assert values[0] == message.time_usec
            assert (values[1], values[-1]) == (message.flags, message.mode)


@pytest.mark.parametrize(
    "damage",
    ["truncated", "bad_crc", "heartbeat_after", "garbage_before", "signed"],
)
def test_anything_but_whole_good_actuator_frames_is_left_to_pymavlink(damage):
    data = bytearray(_answers([[0.5] * 16]))
    if damage == "truncated":
        data = data[:-3]
    elif damage == "bad_crc":
        data[-1] ^= 0xFF
    elif damage == "heartbeat_after":
        px4, sink = _pair(1, 1)
        px4.heartbeat_send(1, 12, 0, 0, 3)
        data += sink.frames[-1]
    elif damage == "garbage_before":
        data = bytearray(b"\x00\x01") + data
    elif damage == "signed":
        data[2] = mavlink.MAVLINK_IFLAG_SIGNED
    assert hil_codec.actuator_controls_frames(bytes(data)) is None


def test_layouts_come_from_pymavlink():
    assert hil_codec.HIL_SENSOR.msgid == mavlink.MAVLINK_MSG_ID_HIL_SENSOR
    assert hil_codec.HIL_ACTUATOR_CONTROLS.crc_extra == (
        mavlink.MAVLink_hil_actuator_controls_message.crc_extra
    )
    assert "attitude_quaternion" in hil_codec.HIL_STATE_QUATERNION.array_fields
