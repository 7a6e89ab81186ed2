"""MAVLink 2 frames of the lockstep messages, packed and parsed without message objects.

pymavlink builds a message object, a header object and several byte arrays per
frame (about 5 us to encode HIL_SENSOR, 7 us to parse HIL_ACTUATOR_CONTROLS); the
lockstep loop sends and receives one of each every 4 ms of simulated time. Here a
frame is one precompiled ``struct.Struct`` pack of the payload, pymavlink's own
framing (MAVLink 2: trailing zero bytes of the payload stripped, header, CRC-16/
MCRF4XX over header and payload plus the message's CRC_EXTRA) and nothing else:
byte for byte pymavlink's output (tests/bridge/px4/test_hil_codec.py). The layouts (message
id, CRC_EXTRA, wire order of the fields, array lengths) are read from the
dialect's classes (bridge.mavlink.dialect), never copied. Signed links are not handled here: the
caller uses pymavlink for them.

The CRC is CRC-16/MCRF4XX (MAVLink's "X.25"), the reflected form of CRC-16/CCITT
(polynomial 0x1021): the bits of every byte reversed, C's ``binascii.crc_hqx`` (the
non-reflected CRC) from 0xFFFF, and the 16-bit result reversed again. ``x25_crc``
is the one implementation of it in the bridge (bridge.px4.hil_decode uses it too).
"""

import binascii
import struct
from collections.abc import Mapping, Sequence
from operator import itemgetter
from typing import Any

from bridge.mavlink.dialect import mavlink

MAVLINK2_MAGIC = 0xFD  # MAVLink 2 start-of-frame
HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sys, comp, id
CRC = struct.Struct("<H")
HEADER_BYTES = HEADER.size  # 10
CRC_BYTES = CRC.size  # 2
FRAME_OVERHEAD_BYTES = HEADER_BYTES + CRC_BYTES  # 12: an unsigned frame is this + payload
CRC_INIT = 0xFFFF
# Each byte with its bits reversed (the reflection of a reflected CRC)
BIT_REVERSED = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))
_crc_hqx = binascii.crc_hqx


def x25_crc(data: bytes | bytearray | memoryview) -> int:
    """MAVLink's checksum (CRC-16/MCRF4XX, X.25, from 0xFFFF) of ``data``.

    A frame's checksum covers its bytes after the magic, then the message's
    CRC_EXTRA byte: ``x25_crc(frame[1:stop] + bytes((crc_extra,)))``.
    """
    register = _crc_hqx(bytes(data).translate(BIT_REVERSED), CRC_INIT)
    return BIT_REVERSED[register & 0xFF] << 8 | BIT_REVERSED[register >> 8]


def _crc_bytes(data: bytes | bytearray) -> bytes:
    """The two checksum bytes (little-endian, as on the wire) of ``data`` (CRC_EXTRA in)."""
    # the reflected register's bytes in big-endian order, each bit-reversed, are the
    # reflected CRC in little-endian order
    return (
        _crc_hqx(data.translate(BIT_REVERSED), CRC_INIT).to_bytes(2, "big").translate(BIT_REVERSED)
    )


class MessageLayout:
    """One message's wire layout, from its pymavlink class."""

    def __init__(self, message_class: Any) -> None:
        """Read id, CRC_EXTRA, field order and array lengths of ``message_class``."""
        self.name: str = message_class.msgname
        self.msgid: int = message_class.id
        self.crc_extra: int = message_class.crc_extra
        self.crc_extra_byte = bytes((self.crc_extra,))
        self.payload = struct.Struct(message_class.unpacker.format)
        self.fields: tuple[str, ...] = tuple(message_class.ordered_fieldnames)
        self.lengths: dict[str, int] = dict(
            zip(message_class.ordered_fieldnames, message_class.array_lengths, strict=True)
        )
        self.array_fields = frozenset(name for name, n in self.lengths.items() if n > 0)
        self._get = itemgetter(*self.fields)
        self._id_low, self._id_high = self.msgid & 0xFFFF, self.msgid >> 16
        self.id_bytes = self.msgid.to_bytes(3, "little")

    def values(self, fields: Mapping[str, Any]) -> list[Any]:
        """The payload's values in wire order (arrays spread) from fields by name."""
        values = self._get(fields)
        if not self.array_fields:
            return list(values)
        spread: list[Any] = []
        for name, value in zip(self.fields, values, strict=True):
            if name in self.array_fields:
                spread.extend(value)
            else:
                spread.append(value)
        return spread

    def slots(self, order: Sequence[str]) -> list[str]:
        """``order`` (field names, each array field standing for its elements) spread."""
        spread: list[str] = []
        for name in order:
            n = self.lengths[name]
            spread.extend([name] if n == 0 else [f"{name}[{i}]" for i in range(n)])
        return spread

    def frame(self, payload: bytes, seq: int, system: int, component: int) -> bytes:
        """The unsigned MAVLink 2 frame of a packed payload (trailing zeros stripped)."""
        payload = payload.rstrip(b"\x00") or payload[:1]  # (pymavlink keeps one byte)
        header = HEADER.pack(
            MAVLINK2_MAGIC,
            len(payload),
            0,
            0,
            seq,
            system,
            component,
            self._id_low,
            self._id_high,
        )
        body = header + payload
        return body + _crc_bytes(body[1:] + self.crc_extra_byte)


HIL_SENSOR = MessageLayout(mavlink.MAVLink_hil_sensor_message)
HIL_GPS = MessageLayout(mavlink.MAVLink_hil_gps_message)
HIL_STATE_QUATERNION = MessageLayout(mavlink.MAVLink_hil_state_quaternion_message)
HIL_ACTUATOR_CONTROLS = MessageLayout(mavlink.MAVLink_hil_actuator_controls_message)


def encode(mav: Any, layout: MessageLayout, fields: Mapping[str, Any]) -> bytes:
    """The frame ``mav`` (a pymavlink MAVLink, unsigned) would send; counts it as sent.

    Advances ``mav``'s sequence number and packet and byte counters as its send does.
    """
    payload = layout.payload.pack(*layout.values(fields))
    frame = layout.frame(payload, mav.seq, mav.srcSystem, mav.srcComponent)
    mav.seq = (mav.seq + 1) % 256
    mav.total_packets_sent += 1
    mav.total_bytes_sent += len(frame)
    return frame


_MAGIC_LEN = [bytes((MAVLINK2_MAGIC, n)) for n in range(256)]  # header bytes 0, 1


class _CrcAfterHeader(dict[int, list[int]]):
    """payload length -> [CRC register after the header's bytes 1..9, for each seq]."""

    def __init__(self, from_incompat: list[bytes]) -> None:
        super().__init__()
        self._from_incompat = from_incompat

    def __missing__(self, n: int) -> list[int]:
        length = bytes((n,))
        registers = [
            _crc_hqx((length + rest).translate(BIT_REVERSED), CRC_INIT)
            for rest in self._from_incompat
        ]
        self[n] = registers
        return registers


class Encoder:
    """Frames of one message from a tuple of values, for one pymavlink MAVLink.

    ``order`` names the fields in the order the producer gives their values (each
    array field standing for its elements, in place); the values are permuted into
    the wire order once per frame by a precompiled ``itemgetter`` (none when the
    orders agree). ``frame(values)`` is ``encode(mav, layout, fields(values))``, byte
    for byte, with ``mav``'s sequence number and counters advanced the same way.
    """

    def __init__(self, mav: Any, layout: MessageLayout, order: Sequence[str]) -> None:
        """Bind ``layout`` to ``mav`` (its system and component ids) and ``order``."""
        produced = layout.slots(order)
        wire = layout.slots(layout.fields)
        if sorted(produced) != sorted(wire):
            raise ValueError(f"{layout.name}: {list(order)} is not its set of fields")
        self.layout = layout
        self.order = tuple(order)
        self._mav = mav
        self._pack = layout.payload.pack
        permutation = [produced.index(slot) for slot in wire]
        self._wire: Any = (
            None if permutation == list(range(len(wire))) else itemgetter(*permutation)
        )
        after_seq = bytes((mav.srcSystem, mav.srcComponent)) + layout.id_bytes
        # header bytes 2..9 (incompat, compat, seq, sys, comp, id) for every seq, and the
        # CRC register after bytes 1..9 for every (len, seq), built lazily per length
        self._from_incompat = [bytes((0, 0, seq)) + after_seq for seq in range(256)]
        self._crc_after = _CrcAfterHeader(self._from_incompat)
        self._extra_reflected = layout.crc_extra_byte.translate(BIT_REVERSED)
        self._lengths = [layout.lengths[name] for name in order]

    def frame(self, values: Sequence[Any]) -> bytes:
        """The frame of ``values`` (in ``order``); counts it as sent by ``mav``."""
        payload = self._pack(*values) if self._wire is None else self._pack(*self._wire(values))
        stripped = payload.rstrip(b"\x00") or payload[:1]  # (pymavlink keeps one byte)
        mav = self._mav
        seq = mav.seq
        n = len(stripped)
        # the checksum runs on from the header's (len, seq): two table lookups, one
        # crc_hqx of the payload's reflected bytes and CRC_EXTRA, no copy of the header
        crc = _crc_hqx(
            stripped.translate(BIT_REVERSED) + self._extra_reflected, self._crc_after[n][seq]
        )
        frame = (
            _MAGIC_LEN[n]
            + self._from_incompat[seq]
            + stripped
            + crc.to_bytes(2, "big").translate(BIT_REVERSED)
        )
        mav.seq = (seq + 1) & 0xFF
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(frame)
        return frame

    def fields(self, values: Sequence[Any]) -> dict[str, Any]:
        """``values`` (in ``order``) by field name, arrays as lists (pymavlink's send)."""
        out: dict[str, Any] = {}
        k = 0
        for name, n in zip(self.order, self._lengths, strict=True):
            if n:
                out[name] = list(values[k : k + n])
                k += n
            else:
                out[name] = values[k]
                k += 1
        return out


_AC = HIL_ACTUATOR_CONTROLS
_AC_SIZE = _AC.payload.size  # 81: time_usec, flags, 16 controls, mode
_AC_FRAME_BYTES = FRAME_OVERHEAD_BYTES + _AC_SIZE  # 93: an unstripped frame
_AC_HEADER_TAIL = _AC.id_bytes  # bytes 7..9 of its header
_AC_EXTRA = _AC.crc_extra_byte
_AC_UNPACK_FROM = _AC.payload.unpack_from
_ZERO_PAYLOAD = bytes(_AC_SIZE)


def parse_actuator_controls(
    data: bytes | bytearray, end: int
) -> tuple[int, tuple[Any, ...]] | None:
    """The HIL_ACTUATOR_CONTROLS in ``data[:end]`` if that is nothing else, else None.

    Returns (how many, the last one's payload values in wire order: time_usec,
    flags, 16 controls, mode), each frame's checksum checked once. None unless the
    bytes are a whole number of unsigned MAVLink 2 HIL_ACTUATOR_CONTROLS frames with
    good checksums (then the caller hands them to pymavlink's parser). No copy of
    an unstripped frame's payload: struct reads it straight from ``data``.
    """
    if (  # lockstep's usual read: one unstripped frame
        end == _AC_FRAME_BYTES
        and data[0] == MAVLINK2_MAGIC
        and data[1] == _AC_SIZE
        and data[2] == 0
        and data[7:10] == _AC_HEADER_TAIL
    ):
        stop = _AC_FRAME_BYTES - CRC_BYTES
        if _crc_bytes(data[1:stop] + _AC_EXTRA) != data[stop:end]:
            return None
        return 1, _AC_UNPACK_FROM(data, HEADER_BYTES)
    k = 0
    count = 0
    last: tuple[Any, ...] | None = None
    while k < end:
        if end - k < FRAME_OVERHEAD_BYTES or data[k] != MAVLINK2_MAGIC or data[k + 2] != 0:
            return None
        length = data[k + 1]
        stop = k + HEADER_BYTES + length
        if length > _AC_SIZE or stop + CRC_BYTES > end or data[k + 7 : k + 10] != _AC_HEADER_TAIL:
            return None
        if _crc_bytes(data[k + 1 : stop] + _AC_EXTRA) != data[stop : stop + CRC_BYTES]:
            return None
        if length == _AC_SIZE:
            last = _AC_UNPACK_FROM(data, k + HEADER_BYTES)
        else:  # the zeros MAVLink 2 stripped
            last = _AC_UNPACK_FROM(bytes(data[k + HEADER_BYTES : stop]) + _ZERO_PAYLOAD)
        count += 1
        k = stop + CRC_BYTES
    return None if last is None else (count, last)
