"""MAVLink 2 message signing for the vehicle's links (docs/PROTOCOL.md section 3).

Once a key is set every outgoing frame is signed and every incoming frame must carry
a valid signature, with a timestamp newer than the last one of its stream (link id,
system, component), or be one of the few messages a radio injects unsigned
(``DEFAULT_ALLOW_UNSIGNED``, as ArduPilot allows). Rejected frames are counted and
dropped by the endpoint (bridge.mavlink.endpoints), never acted on.

The key is 32 bytes: a file holding 64 hex digits, or a passphrase, which becomes
its SHA-256 digest as MAVProxy's ``signing setup`` and QGC do. The key is never
printed or logged (``SigningConfig``'s repr hides it). The timestamp (10 us units
since 2015-01-01 00:00 UTC) starts at the later of the wall clock and the last one
saved, and is saved on close, so that a restart never signs with a timestamp a
peer has seen already.
"""

import hashlib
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


class Signer:
    """Signs the links of one vehicle: ``attach`` each peer's MAVLink, ``save`` at the end."""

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
        signing.link_id = self._next_link_id
        signing.timestamp = max(self.timestamp, timestamp_now())
        self._next_link_id = (self._next_link_id + 1) % 256
        self._mavs.append(mav)

    def detach(self, mav: Any) -> None:
        """Forget ``mav`` (its peer left), keeping its timestamp."""
        if mav in self._mavs:
            self._start = max(self._start, mav.signing.timestamp)
            self._mavs.remove(mav)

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
