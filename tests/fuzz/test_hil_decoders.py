"""Hypothesis properties of the HIL decoders: a value or our documented error, nothing else.

bridge.px4.hil_decode: ``decode`` of any HIL_SENSOR, HIL_GPS or HIL_STATE_QUATERNION
(random payload bytes, so every float may be NaN or infinite and every integer at
its bounds) gives readings or raises HilDecodeError; ``HilFrameReader.read`` of any
bytes (random, and CRC-correct frames with random payloads, cut anywhere) gives
messages or raises pymavlink's MAVError (what its callers catch), and for whole
CRC-correct frames gives what pymavlink gives, however the stream is cut.
bridge.px4.hil_codec: ``parse_actuator_controls`` of any bytes gives None or
(count, values) and the values are pymavlink's for the last frame.

Bounded: 150 examples a property, derandomized; ``SITL_FUZZ_EXAMPLES=N`` runs N
from a random seed (tests/support/fuzzing.py).
"""

import math
from typing import get_args

from fuzzing import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from bridge.mavlink.dialect import mavlink
from bridge.px4.hil_codec import (
    HIL_ACTUATOR_CONTROLS,
    HIL_GPS,
    HIL_SENSOR,
    HIL_STATE_QUATERNION,
    parse_actuator_controls,
)
from bridge.px4.hil_decode import HilDecodeError, HilFrameReader, HilState, decode
from sitl.sensors import Reading

EXAMPLES = 150
HIL_LAYOUTS = (HIL_SENSOR, HIL_GPS, HIL_STATE_QUATERNION)
SETTINGS = fuzz_settings(EXAMPLES)


def parser() -> mavlink.MAVLink:
    """A MAVLink 2 parser as the PX4 side has one (robust parsing)."""
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    return mav


@st.composite
def hil_frames(draw: st.DrawFn, layouts=HIL_LAYOUTS) -> bytes:
    """An unsigned MAVLink 2 frame of a HIL message: random payload, right checksum."""
    layout = draw(st.sampled_from(layouts))
    payload = draw(st.binary(min_size=1, max_size=layout.payload.size))
    seq = draw(st.integers(0, 255))
    return layout.frame(payload, seq, 1, 1)


def read_all(data: bytes, cuts: list[int]) -> list:
    """What a HilFrameReader gives for ``data`` fed in pieces cut at ``cuts``."""
    reader = HilFrameReader(parser())
    out = []
    start = 0
    for cut in [*sorted(cuts), len(data)]:
        out += reader.read(data[start:cut])
        start = cut
    return out


def fields(message) -> tuple:
    """A message's fields by name, in pymavlink's order (NaN-safe compare via repr)."""
    cls = mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{message.get_type()}")]
    return tuple(repr(getattr(message, name)) for name in cls.ordered_fieldnames)


@SETTINGS
@given(st.lists(hil_frames(), min_size=1, max_size=6), st.data())
def test_any_hil_frame_decodes_to_readings_or_a_hil_decode_error(frames, data):
    stream = b"".join(frames)
    cuts = data.draw(st.lists(st.integers(0, len(stream)), max_size=4))
    messages = read_all(stream, cuts)
    expected = parser().parse_buffer(stream) or []
    assert [fields(m) for m in messages] == [fields(m) for m in expected]
    for message in messages:
        try:
            values = list(decode(message))
        except HilDecodeError:
            continue
        for value in values:
            assert isinstance(value, (HilState, *get_args(Reading)))
            assert math.isfinite(value.time_s)


@SETTINGS
@given(
    st.lists(
        st.one_of(st.binary(max_size=80), hil_frames(), hil_frames().map(lambda f: f[:-3])),
        max_size=6,
    ),
    st.data(),
)
def test_any_bytes_read_to_messages_or_a_mavlink_error(pieces, data):
    stream = b"".join(pieces)
    cuts = data.draw(st.lists(st.integers(0, len(stream)), max_size=4))
    reader = HilFrameReader(parser())
    start = 0
    for cut in [*sorted(cuts), len(stream)]:
        try:
            messages = reader.read(stream[start:cut])
        except mavlink.MAVError:
            messages = []
        start = cut
        for message in messages:
            assert isinstance(message.get_type(), str)
    assert reader.pending >= 0


@st.composite
def actuator_frames(draw: st.DrawFn) -> bytes:
    """HIL_ACTUATOR_CONTROLS frames with random payloads and right checksums."""
    layout = HIL_ACTUATOR_CONTROLS
    payload = draw(st.binary(min_size=1, max_size=layout.payload.size))
    return layout.frame(payload, draw(st.integers(0, 255)), 1, 1)


@SETTINGS
@given(
    st.lists(st.one_of(actuator_frames(), st.binary(max_size=40)), min_size=1, max_size=4),
    st.data(),
)
def test_actuator_controls_parse_to_none_or_pymavlinks_values(pieces, data):
    stream = b"".join(pieces)
    end = data.draw(st.integers(0, len(stream)))
    answer = parse_actuator_controls(bytearray(stream), end)
    if answer is None:
        return
    count, values = answer
    messages = [m for m in parser().parse_buffer(stream[:end]) or [] if m.get_type() != "BAD_DATA"]
    assert count == len(messages)
    last = messages[-1]
    expected = (last.time_usec, last.flags, *last.controls, last.mode)
    assert [repr(v) for v in values] == [
        repr(float(v)) if isinstance(v, float) else repr(v) for v in expected
    ]
