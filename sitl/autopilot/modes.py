"""The autopilot's flight modes and the pilot's sticks: what a ground station selects.

Modes keep ArduPlane's numbers (ArduPlane/mode.h ``Mode::Number``, the HEARTBEAT
custom_mode). Stick modes (MANUAL, STABILIZE, FBWA) read a ``PilotInput`` (sticks in
[-1, 1], throttle in [0, 1]); the others fly a navigation target.
"""

from dataclasses import dataclass
from enum import IntEnum


class Mode(IntEnum):
    """ArduPlane flight modes (ArduPlane/mode.h Mode::Number)."""

    MANUAL = 0
    STABILIZE = 2
    FBWA = 5
    AUTO = 10
    RTL = 11
    LOITER = 12
    TAKEOFF = 13
    GUIDED = 15


# The modes flown from the pilot's sticks (no navigation target).
STICK_MODES = frozenset({Mode.MANUAL, Mode.STABILIZE, Mode.FBWA})
# The modes the altitude floor and the GPS-loss hold guard.
FLOOR_MODES = frozenset({Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.GUIDED})


@dataclass(frozen=True)
class PilotInput:
    """Sticks in [-1, 1] (+ right, + nose up, + nose right) and throttle [0, 1]."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    throttle: float | None = None  # None: the trim throttle
