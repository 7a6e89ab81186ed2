"""Small parts the MAVLink links share (bridge.px4.link, autopilot_client, vehicle).

A link's counters with their one-line report, and the file object pymavlink
encodes frames into.
"""

from dataclasses import dataclass


@dataclass
class Counters:
    """Base of a link's counters (dataclass fields of int); ``line()`` reports them all."""

    def line(self) -> str:
        """One ``name=value`` line of every counter."""
        return " ".join(f"{k}={v}" for k, v in vars(self).items())


class FrameBuffer:
    """The file pymavlink writes encoded frames to: kept in ``frames`` until sent."""

    def __init__(self) -> None:
        """Empty."""
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        """Keep one encoded frame."""
        self.frames.append(data)
