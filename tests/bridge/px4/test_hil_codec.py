"""bridge.px4.hil_codec frames the HIL messages byte for byte as pymavlink does, and parses
HIL_ACTUATOR_CONTROLS as pymavlink does (or declines, leaving the bytes to pymavlink)."""

import os
import random

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.generator.mavcrc import x25crc

from bridge.px4 import hil_codec
from bridge.px4.hil_messages import (
    HIL_GPS_ORDER,
    HIL_SENSOR_ORDER,
    HIL_STATE_QUATERNION_ORDER,
    SensorLatch,
    hil_gps,
    hil_gps_values,
    hil_sensor,
    hil_sensor_values,
    hil_state_quaternion,
    hil_state_quaternion_values,
)
from bridge.px4.run import FlyRequest, build_world
from sitl.profile.aircraft import load_aircraft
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
        assert hil_codec.x25_crc(data + bytes((extra,))) == expected.crc
        assert hil_codec.x25_crc(bytearray(data)) == x25crc(data).crc
    assert hil_codec.x25_crc(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check value


def test_the_bridge_has_one_checksum():
    from bridge.px4 import hil_decode

    assert hil_decode.x25_crc is hil_codec.x25_crc


def _flight_fields(seconds: float = 3.0, values: bool = False):
    """Every message's fields (or values) along a few seconds of a real air-start flight."""
    world, controls = build_world(FlyRequest(aircraft=load_aircraft("c172"), air_start=True))
    latch = SensorLatch()
    for _ in range(round(seconds / 0.004)):
        readings = world.step(controls)
        latch.update(readings)
        truth = world.simulation.truth()
        if values:
            yield hil_codec.HIL_SENSOR, hil_sensor_values(world.time_s, latch)
            yield hil_codec.HIL_STATE_QUATERNION, hil_state_quaternion_values(truth)
            for reading in latch.gps:
                yield hil_codec.HIL_GPS, hil_gps_values(world.time_s, reading)
            continue
        yield hil_codec.HIL_SENSOR, hil_sensor(world.time_s, latch)
        yield hil_codec.HIL_STATE_QUATERNION, hil_state_quaternion(truth)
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


ORDER = {
    "HIL_SENSOR": HIL_SENSOR_ORDER,
    "HIL_GPS": HIL_GPS_ORDER,
    "HIL_STATE_QUATERNION": HIL_STATE_QUATERNION_ORDER,
}


def test_encoders_frame_values_as_pymavlink_frames_their_fields():
    """The per-step path (values tuples, Encoder) sends pymavlink's bytes, seq and counters."""
    ours, _ = _pair()
    theirs, sink = _pair()
    encoders = {
        layout.name: hil_codec.Encoder(ours, layout, ORDER[layout.name])
        for layout in (hil_codec.HIL_SENSOR, hil_codec.HIL_GPS, hil_codec.HIL_STATE_QUATERNION)
    }
    kinds = set()
    for layout, values in _flight_fields(values=True):
        encoder = encoders[layout.name]
        frame = encoder.frame(values)
        getattr(theirs, SEND[layout.name])(**encoder.fields(values))
        assert frame == sink.frames[-1], layout.name
        kinds.add(layout.name)
    assert kinds == set(ORDER)
    assert ours.seq == theirs.seq and ours.total_bytes_sent == theirs.total_bytes_sent


def test_values_and_fields_are_the_same_numbers():
    fields = list(_flight_fields(seconds=1.0))
    values = list(_flight_fields(seconds=1.0, values=True))
    assert len(fields) == len(values)
    ours, _ = _pair()
    for (layout, by_name), (layout_too, in_order) in zip(fields, values, strict=True):
        assert layout is layout_too
        encoder = hil_codec.Encoder(ours, layout, ORDER[layout.name])
        assert encoder.fields(in_order) == by_name


def test_an_encoder_refuses_an_order_that_is_not_the_messages_fields():
    ours, _ = _pair()
    with pytest.raises(ValueError, match="HIL_SENSOR"):
        hil_codec.Encoder(ours, hil_codec.HIL_SENSOR, HIL_SENSOR_ORDER[:-1])


def test_all_zero_payload_keeps_one_byte_as_pymavlink():
    fields = dict.fromkeys(hil_codec.HIL_GPS.fields, 0)
    ours, _ = _pair()
    theirs, sink = _pair()
    frame = hil_codec.encode(ours, hil_codec.HIL_GPS, fields)
    theirs.hil_gps_send(**fields)
    assert frame == sink.frames[-1] and frame[1] == 1


def _answer_frames(controls_list, mode=128, flags=1):
    px4, sink = _pair(1, 1)
    for i, controls in enumerate(controls_list):
        px4.hil_actuator_controls_send(1000 * i, controls, mode, flags)
    return sink.frames


def _answers(controls_list, mode=128, flags=1):
    return b"".join(_answer_frames(controls_list, mode, flags))


def _read(data: bytes):
    """As the link reads: into a preallocated buffer (stale bytes after the end)."""
    buffer = bytearray(b"\xfd" * 4096)
    buffer[: len(data)] = data
    return hil_codec.parse_actuator_controls(buffer, len(data))


def test_actuator_controls_parsed_as_pymavlink_parses_them():
    rng = random.Random(3)
    batches = [[[rng.uniform(-1, 1) for _ in range(16)] for _ in range(k)] for k in (1, 2, 5)]
    batches.append([[0.0] * 16])  # all-zero controls: a payload stripped to a few bytes
    for mode in (128, 0):  # (mode 0, disarmed, is the last byte: stripped too)
        for batch in batches:
            frames = _answer_frames(batch, mode=mode)
            reader, _ = _pair(9, 9)
            theirs = reader.parse_buffer(b"".join(frames))
            assert len(theirs) == len(batch)
            for frame, message in zip(frames, theirs, strict=True):
                count, values = _read(frame)
                assert count == 1
                assert values[2:18] == tuple(message.controls)
                assert values[0] == message.time_usec
                assert (values[1], values[18]) == (message.flags, message.mode)
            count, last = _read(b"".join(frames))  # several at once: counted, the last kept
            assert count == len(batch) and last == _read(frames[-1])[1]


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
    assert _read(bytes(data)) is None


def test_nothing_read_is_no_answer():
    assert hil_codec.parse_actuator_controls(bytearray(10), 0) is None


def test_layouts_come_from_pymavlink():
    assert hil_codec.HIL_SENSOR.msgid == mavlink.MAVLINK_MSG_ID_HIL_SENSOR
    assert hil_codec.HIL_ACTUATOR_CONTROLS.crc_extra == (
        mavlink.MAVLink_hil_actuator_controls_message.crc_extra
    )
    assert "attitude_quaternion" in hil_codec.HIL_STATE_QUATERNION.array_fields
