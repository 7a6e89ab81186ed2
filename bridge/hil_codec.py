"""MAVLink 2 frames of the lockstep messages, packed and parsed without message objects.

pymavlink builds a message object, a header object and several byte arrays per
frame (about 5 us to encode HIL_SENSOR, 7 us to parse HIL_ACTUATOR_CONTROLS); the
lockstep loop sends and receives one of each every 4 ms of simulated time. Here a
frame is one precompiled ``struct.Struct`` pack of the payload, pymavlink's own
framing (MAVLink 2: trailing zero bytes of the payload stripped, header, CRC-16/
MCRF4XX over header and payload plus the message's CRC_EXTRA) and nothing else:
byte for byte pymavlink's output (tests/test_hil_codec.py). The layouts (message
id, CRC_EXTRA, wire order of the fields, array lengths) are read from pymavlink's
``common`` dialect classes, never copied. Signed links are not handled here: the
caller uses pymavlink for them.

The CRC is CRC-16/MCRF4XX, the reflected form of CRC-16/CCITT (polynomial 0x1021):
the bits of every byte reversed, C's ``binascii.crc_hqx`` (the non-reflected CRC)
from 0xFFFF, and the 16-bit result reversed again.
"""

import binascii
import os
import struct
from collections.abc import Mapping, Sequence
from operator import itemgetter
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink

MAVLINK2_MAGIC = 0xFD  # MAVLink 2 start-of-frame
HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sys, comp, id
CRC = struct.Struct("<H")
HEADER_BYTES = HEADER.size  # 10
CRC_BYTES = CRC.size  # 2
FRAME_OVERHEAD_BYTES = HEADER_BYTES + CRC_BYTES  # 12: an unsigned frame is this + payload
# Each byte with its bits reversed (the reflection of a reflected CRC)
_REVERSED = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def crc16_mcrf4xx(data: bytes, crc_extra: int) -> int:
    """MAVLink's X.25 checksum (CRC-16/MCRF4XX from 0xFFFF) of ``data`` then ``crc_extra``."""
    register = binascii.crc_hqx((data + bytes((crc_extra,))).translate(_REVERSED), 0xFFFF)
    return (_REVERSED[register & 0xFF] << 8) | _REVERSED[register >> 8]


class MessageLayout:
    """One message's wire layout, from its pymavlink class."""

    def __init__(self, message_class: Any) -> None:
        """Read id, CRC_EXTRA, field order and array lengths of ``message_class``."""
        self.name: str = message_class.msgname
        self.msgid: int = message_class.id
        self.crc_extra: int = message_class.crc_extra
        self.payload = struct.Struct(message_class.unpacker.format)
        self.fields: tuple[str, ...] = tuple(message_class.ordered_fieldnames)
        lengths = dict(
            zip(message_class.ordered_fieldnames, message_class.array_lengths, strict=True)
        )
        self.array_fields = frozenset(name for name, n in lengths.items() if n > 0)
        self._get = itemgetter(*self.fields)
        self._id_low, self._id_high = self.msgid & 0xFFFF, self.msgid >> 16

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
        return body + CRC.pack(crc16_mcrf4xx(body[1:], self.crc_extra))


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


def actuator_controls_frames(data: bytes) -> list[tuple[Any, ...]] | None:
    """The HIL_ACTUATOR_CONTROLS of ``data`` if it is nothing else, else None.

    Each as its payload's values in wire order: (time_usec, flags, 16 controls, mode).
    None unless ``data`` is a whole number of unsigned MAVLink 2 HIL_ACTUATOR_CONTROLS
    frames with good checksums (then the caller hands it to pymavlink's parser).
    """
    layout = HIL_ACTUATOR_CONTROLS
    size = layout.payload.size
    out = []
    k, end = 0, len(data)
    while k < end:
        if end - k < FRAME_OVERHEAD_BYTES or data[k] != MAVLINK2_MAGIC or data[k + 2] != 0:
            return None
        length = data[k + 1]
        stop = k + HEADER_BYTES + length
        msgid = data[k + 7] | data[k + 8] << 8 | data[k + 9] << 16
        if msgid != layout.msgid or length > size or stop + CRC_BYTES > end:
            return None
        (crc,) = CRC.unpack_from(data, stop)
        if crc != crc16_mcrf4xx(data[k + 1 : stop], layout.crc_extra):
            return None
        payload = data[k + HEADER_BYTES : stop]
        if length < size:
            payload += bytes(size - length)  # the zeros MAVLink 2 stripped
        out.append(layout.payload.unpack(payload))
        k = stop + CRC_BYTES
    return out


def controls_of(values: Sequence[Any]) -> tuple[float, ...]:
    """The 16 controls of HIL_ACTUATOR_CONTROLS payload values (wire order)."""
    return tuple(values[2:18])
