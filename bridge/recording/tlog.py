"""Telemetry logs (``.tlog``): the format pymavlink, MAVExplorer and QGC read.

A tlog is a plain sequence of records, nothing before or between them::

    8 bytes  big-endian unsigned: microseconds since the Unix epoch (UTC)
    N bytes  one raw MAVLink frame (MAVLink 2: 0xFD, len, incompat, compat, seq,
             sysid, compid, msgid[3], payload[len], crc[2], signature[13] if signed;
             MAVLink 1: 0xFE, len, seq, sysid, compid, msgid, payload[len], crc[2])

(docs/PROTOCOL.md section 4; pymavlink's ``mavutil.mavlogfile`` reads exactly this.)
``TlogWriter`` appends records; ``read_records`` gives them back as raw bytes (to
resend them unchanged) and ``read_messages`` as pymavlink messages through
``mavutil.mavlink_connection``, the reader mavlogdump.py and MAVExplorer use.
"""

import binascii
import struct
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from bridge.mavlink.dialect import DIALECT, mavutil

TIMESTAMP = struct.Struct(">Q")  # microseconds since the Unix epoch, big-endian
MAVLINK2_MAGIC = 0xFD
MAVLINK1_MAGIC = 0xFE
MAVLINK2_HEADER_BYTES = 10
MAVLINK1_HEADER_BYTES = 6
CRC_BYTES = 2
SIGNATURE_BYTES = 13
INCOMPAT_SIGNED = 0x01  # MAVLink 2 incompat_flags bit: a signature follows the CRC
WRITE_BUFFER_BYTES = 1 << 16
US_PER_S = 1_000_000


# The bits of each byte reversed: CRC-16/MCRF4XX is the reflected CRC-16/CCITT, so
# it is C's binascii.crc_hqx over bit-reversed bytes, bit-reversed back.
_REVERSED = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def mavlink_crc(data: bytes, crc_extra: int) -> int:
    """MAVLink's checksum (CRC-16/MCRF4XX from 0xFFFF) of ``data`` then ``crc_extra``.

    ``data`` is the frame from its length byte to the payload's end.
    """
    register = binascii.crc_hqx((data + bytes((crc_extra,))).translate(_REVERSED), 0xFFFF)
    return (_REVERSED[register & 0xFF] << 8) | _REVERSED[register >> 8]


class TlogError(ValueError):
    """A tlog that is not one: names the file, the byte offset and what is wrong."""


def frame_length(data: bytes | bytearray | memoryview, offset: int = 0) -> int:
    """Length [bytes] of the MAVLink frame starting at ``offset`` (ValueError if none)."""
    if len(data) - offset < 2:
        raise ValueError("no MAVLink frame: fewer than 2 bytes")
    magic, payload = data[offset], data[offset + 1]
    if magic == MAVLINK2_MAGIC:
        if len(data) - offset < 3:
            raise ValueError("MAVLink 2 frame cut before its incompat_flags")
        signed = data[offset + 2] & INCOMPAT_SIGNED
        return MAVLINK2_HEADER_BYTES + payload + CRC_BYTES + (SIGNATURE_BYTES if signed else 0)
    if magic == MAVLINK1_MAGIC:
        return MAVLINK1_HEADER_BYTES + payload + CRC_BYTES
    raise ValueError(f"no MAVLink frame: start byte 0x{magic:02X} (expected 0xFD or 0xFE)")


class TlogWriter:
    """Appends (timestamp, frame) records to a new ``.tlog`` file; a context manager."""

    def __init__(self, path: str | Path) -> None:
        """Create (or truncate) ``path``; OSError names it when it cannot be written."""
        self.path = Path(path)
        self._file: BinaryIO | None = open(self.path, "wb", buffering=WRITE_BUFFER_BYTES)  # noqa: SIM115
        self.records = 0
        self.bytes_written = 0

    def write(self, frame: bytes, time_us: int) -> None:
        """One record: ``frame`` (one whole MAVLink frame) stamped ``time_us`` [us since epoch]."""
        if self._file is None:
            raise ValueError(f"{self.path}: the tlog is closed")
        # one call: a signal between two writes would leave half a record
        self._file.write(TIMESTAMP.pack(time_us) + frame)
        self.records += 1
        self.bytes_written += TIMESTAMP.size + len(frame)

    @property
    def closed(self) -> bool:
        """True once closed."""
        return self._file is None

    def flush(self) -> None:
        """Push the buffered records to the file."""
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Flush and close (a second call does nothing)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> "TlogWriter":
        """The writer itself."""
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Close."""
        self.close()


def read_records(path: str | Path) -> Iterator[tuple[int, bytes]]:
    """Every record of a tlog: (microseconds since the epoch, raw frame bytes).

    Raises TlogError naming the file and the byte offset of a record that is cut
    short or does not start a MAVLink frame.
    """
    path = Path(path)
    data = path.read_bytes()
    offset = 0
    end = len(data)
    while offset < end:
        if end - offset < TIMESTAMP.size + 2:
            raise TlogError(f"{path}: record at byte {offset} is cut short (file ends)")
        (time_us,) = TIMESTAMP.unpack_from(data, offset)
        start = offset + TIMESTAMP.size
        try:
            length = frame_length(data, start)
        except ValueError as error:
            raise TlogError(f"{path}: record at byte {offset}: {error}") from None
        if start + length > end:
            raise TlogError(
                f"{path}: record at byte {offset}: frame of {length} bytes cut short (file ends)"
            )
        yield time_us, data[start : start + length]
        offset = start + length


def read_messages(path: str | Path, dialect: str = DIALECT) -> Iterator[tuple[int, Any]]:
    """Every message of a tlog as pymavlink reads it: (us since the epoch, message).

    Through ``mavutil.mavlink_connection`` (the reader of mavlogdump.py and
    MAVExplorer); frames with a bad CRC are skipped as pymavlink skips them. TlogError
    when there is no such file, or when pymavlink's reader fails on it: the index it
    builds when opening a log (``mavmmaplog``) raises AttributeError when the first
    frame of a message type is cut short or damaged (a last record cut by a kill).
    """
    path = Path(path)
    if not path.is_file():
        raise TlogError(f"{path}: no such file")
    try:
        log = mavutil().mavlink_connection(str(path), dialect=dialect, notimestamps=False)
    except Exception as error:  # (pymavlink's, on damaged frames: see the docstring)
        raise TlogError(f"{path}: pymavlink's log reader fails on it: {error!r}") from None
    try:
        position = -1
        while True:
            message = log.recv_msg()
            if message is None:
                if log.f.tell() == position:  # nothing more read: the end (or a cut frame)
                    break
                position = log.f.tell()
                continue
            if message.get_type() == "BAD_DATA":
                continue
            yield round(message._timestamp * US_PER_S), message
    finally:
        log.close()
