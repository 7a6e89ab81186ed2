"""MAVLink 2 message signing for the vehicle's links (docs/PROTOCOL.md section 3).

Once a key is set every outgoing frame is signed and every incoming frame must carry
a valid signature, with a timestamp newer than the last one of its stream (link id,
system, component), or be one of the few messages a radio injects unsigned
(``DEFAULT_ALLOW_UNSIGNED``, as ArduPilot allows). Rejected frames are counted and
dropped by the endpoint (bridge.mavlink.endpoints), never acted on.

The signature is checked here (``Signer.verify``), not by pymavlink: its check keeps
the stream timestamps per parser, that is per peer socket, so a captured frame sent
again from another port (or after the peer was forgotten) starts a "new stream" and
is obeyed; and it stores a stream's timestamp before it checks the signature, so one
frame signed with a wrong key and a far-future timestamp locks the real station
out. The Signer keeps one table of streams for all the links of the vehicle, and only
a frame whose signature verifies advances its stream (the MAVLink 2 signing rules).

The key is 32 bytes: a file holding 64 hex digits, or a passphrase, which becomes
its SHA-256 digest as MAVProxy's ``signing setup`` and QGC do. The key is never
printed or logged (``SigningConfig``'s repr hides it). The timestamp (10 us units
since 2015-01-01 00:00 UTC) starts at the later of the wall clock and the last one
saved, and is saved on close, so that a restart never signs with a timestamp a
peer has seen already.
"""

import hashlib
import hmac
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bridge.mavlink.dialect import mavlink

KEY_BYTES = 32  # MAVLink 2 signing: a 256-bit secret key
KEY_HEX_DIGITS = 2 * KEY_BYTES
# Signing timestamps count 10 us ticks from 2015-01-01 00:00:00 UTC (MAVLink 2 spec).
EPOCH_2015_UNIX_S = 1_420_070_400
TICKS_PER_S = 100_000
# What a telemetry radio injects without a key (ArduPilot's GCS_MAVLINK accepts it).
DEFAULT_ALLOW_UNSIGNED = frozenset({"RADIO_STATUS"})
TIMESTAMP_SUFFIX = ".timestamp"  # next to the key file unless given
# The signature block ending a signed frame (MAVLink 2 signing spec): link id (1 byte),
# timestamp (6 bytes, little-endian), signature (the first 6 bytes of the SHA-256 of
# key + header + payload + CRC + link id + timestamp).
SIGNATURE_BYTES = 6
TIMESTAMP_BYTES = 6
SIGNATURE_BLOCK_BYTES = 1 + TIMESTAMP_BYTES + SIGNATURE_BYTES
# A stream not seen before is accepted if its timestamp is at most one minute behind
# ours (MAVLink 2 signing spec, as pymavlink and ArduPilot do) [10 us ticks].
NEW_STREAM_WINDOW_TICKS = 60 * TICKS_PER_S


class SigningKeyError(ValueError):
    """A key file that does not give a usable key (the message never shows the key)."""


def key_from_text(text: str) -> bytes:
    """The 32-byte key of ``text``: 64 hex digits as they are, else SHA-256 of a passphrase."""
    text = text.strip()
    if not text:
        raise SigningKeyError("the signing key is empty")
    if len(text) == KEY_HEX_DIGITS:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass  # 64 characters that are not hex: a passphrase
    return hashlib.sha256(text.encode("utf-8")).digest()


def timestamp_now() -> int:
    """The signing timestamp of the wall clock now [10 us since 2015-01-01]."""
    return int((max(time.time(), EPOCH_2015_UNIX_S) - EPOCH_2015_UNIX_S) * TICKS_PER_S)


@dataclass(frozen=True)
class SigningConfig:
    """A key, the messages accepted unsigned, where the timestamp is kept."""

    key: bytes = field(repr=False)
    allow_unsigned: frozenset[str] = DEFAULT_ALLOW_UNSIGNED
    timestamp_path: Path | None = None

    def __post_init__(self) -> None:
        """Refuse a key of the wrong length."""
        if len(self.key) != KEY_BYTES:
            raise SigningKeyError(f"a signing key has {KEY_BYTES} bytes, not {len(self.key)}")
        names = {message.msgname for message in mavlink.mavlink_map.values()}
        unknown = sorted(n for n in self.allow_unsigned if n not in names)
        if unknown:
            raise ValueError(f"allow-unsigned: no such message {', '.join(unknown)}")

    @classmethod
    def from_file(
        cls, path: str | Path, timestamp_path: str | Path | None = None
    ) -> "SigningConfig":
        """The key in ``path`` (hex or passphrase); the timestamp beside it unless given."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SigningKeyError(f"signing key file {str(path)!r}: {exc}") from exc
        stamp = (
            Path(timestamp_path) if timestamp_path else path.with_name(path.name + TIMESTAMP_SUFFIX)
        )
        return cls(key_from_text(text), timestamp_path=stamp)


def signature(key: bytes, signed_part: bytes) -> bytes:
    """The 6-byte signature of a frame: SHA-256 of key + the frame up to it, first 48 bits."""
    return hashlib.sha256(key + signed_part).digest()[:SIGNATURE_BYTES]


class Signer:
    """Signs the links of one vehicle: ``attach`` each peer's MAVLink, ``save`` at the end.

    ``streams``: the last verified timestamp of every stream (link id, system id,
    component id) heard on any link [10 us ticks]; only key holders add to it.
    ``replayed`` / ``forged``: frames refused as not newer than their stream (or a new
    stream more than a minute old) / with a signature that does not verify.
    """

    def __init__(self, config: SigningConfig) -> None:
        """Start at the later of the wall clock and the saved timestamp."""
        self.config = config
        self._allowed_ids = frozenset(
            msg_id
            for msg_id, message in mavlink.mavlink_map.items()
            if message.msgname in config.allow_unsigned
        )
        self._mavs: list[Any] = []
        self._next_link_id = 0
        self._start = max(timestamp_now(), self._saved() + 1)
        self.streams: dict[tuple[int, int, int], int] = {}
        self.replayed = 0
        self.forged = 0

    def _saved(self) -> int:
        path = self.config.timestamp_path
        if path is None:
            return 0
        try:
            return int(path.read_text(encoding="ascii").strip() or 0)
        except FileNotFoundError:
            return 0
        except (OSError, ValueError) as exc:
            raise SigningKeyError(f"signing timestamp file {str(path)!r}: {exc}") from exc

    @property
    def timestamp(self) -> int:
        """The newest timestamp used or seen on any link [10 us since 2015-01-01]."""
        return max([self._start, *(mav.signing.timestamp for mav in self._mavs)])

    def attach(self, mav: Any) -> None:
        """Sign ``mav``'s frames and check its peer's (a link id of its own)."""
        signing = mav.signing
        signing.secret_key = self.config.key
        signing.sign_outgoing = True
        signing.allow_unsigned_callback = self._allow_unsigned
        # pymavlink's decode calls mav.check_signature(frame, system, component) for a
        # signed frame: ours, with the streams of every link, instead of its own
        mav.check_signature = lambda frame, system, component: self.verify(
            mav, frame, system, component
        )
        signing.link_id = self._next_link_id
        signing.timestamp = max(self.timestamp, timestamp_now())
        self._next_link_id = (self._next_link_id + 1) % 256
        self._mavs.append(mav)

    def detach(self, mav: Any) -> None:
        """Forget ``mav`` (its peer left), keeping its timestamp."""
        if mav in self._mavs:
            self._start = max(self._start, mav.signing.timestamp)
            self._mavs.remove(mav)

    def verify(self, mav: Any, frame: bytes, system_id: int, component_id: int) -> bool:
        """Whether the signed ``frame`` (a whole frame, CRC checked) from ``mav``'s peer is good.

        Good: its signature verifies with the key, then its timestamp is newer than the
        last of its stream (link id, ``system_id``, ``component_id``) on any link, or, for
        a stream not heard before, at most a minute older than ours. Only then does the
        stream (and the timestamp ``mav`` signs with next) move to it.
        """
        block = frame[-SIGNATURE_BLOCK_BYTES:]
        if len(frame) <= SIGNATURE_BLOCK_BYTES or not hmac.compare_digest(
            signature(self.config.key, bytes(frame[:-SIGNATURE_BYTES])),
            bytes(block[-SIGNATURE_BYTES:]),
        ):
            self.forged += 1
            return False
        link_id = block[0]
        stamp = int.from_bytes(block[1 : 1 + TIMESTAMP_BYTES], "little")
        stream = (link_id, system_id, component_id)
        last = self.streams.get(stream)
        too_old = (
            stamp <= last if last is not None else stamp + NEW_STREAM_WINDOW_TICKS < self.timestamp
        )
        if too_old:
            self.replayed += 1
            return False
        self.streams[stream] = stamp
        mav.signing.timestamp = max(mav.signing.timestamp, stamp)
        return True

    def _allow_unsigned(self, mav: Any, msg_id: int) -> bool:
        return msg_id in self._allowed_ids

    def save(self) -> None:
        """Keep the timestamp for the next run (written atomically)."""
        path = self.config.timestamp_path
        if path is None:
            return
        temporary = path.with_name(path.name + ".tmp")
        temporary.write_text(f"{self.timestamp}\n", encoding="ascii")
        os.replace(temporary, path)
