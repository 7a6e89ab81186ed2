"""SI values -> MAVLink's integer fields: round to the nearest, saturate at the type's range.

One rule for every link (the vehicle's telemetry and mission items, PX4's HIL
messages): a finite value is rounded as Python's ``round`` does (half to even)
and clamped to the field's range, so an out-of-range speed reads as the largest
one the field holds, never as a wrapped number. A non-finite value (NaN, +-inf)
carries no number: signed fields get 0 (MAVLink has no "unknown" for them; 0 is
what a ground station shows as nothing), ``uint16_or_unknown`` gives the field's
"unknown" value, 65535 (eph, epv, vel, cog, airspeeds), as does None.
The caller scales to the field's unit first (degE7, mm, cm/s, mG).
"""

import math

INT16_MIN = -(2**15)
INT16_MAX = 2**15 - 1
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1
UINT16_UNKNOWN = 2**16 - 1  # MAVLink's "unknown" of a uint16 field
UINT16_MAX_KNOWN = UINT16_UNKNOWN - 1  # the largest uint16 that is a value


def _saturated(value: float, low: int, high: int) -> int:
    """``value`` outside [low, high]: the nearer bound, or 0 when it is not finite."""
    if not math.isfinite(value):
        return 0
    return low if value < low else high


def int16(value: float) -> int:
    """An int16 field: ``value`` rounded, clamped to -32768..32767; NaN and +-inf -> 0."""
    if INT16_MIN <= value <= INT16_MAX:
        return round(value)
    return _saturated(value, INT16_MIN, INT16_MAX)


def int32(value: float) -> int:
    """An int32 field: ``value`` rounded, clamped to the int32 range; NaN and +-inf -> 0."""
    if INT32_MIN <= value <= INT32_MAX:
        return round(value)
    return _saturated(value, INT32_MIN, INT32_MAX)


def uint16_or_unknown(value: float | None) -> int:
    """A uint16 field with 65535 for unknown: rounded, clamped to 0..65534; None, NaN, inf: 65535.

    A negative value (of a magnitude: accuracy, speed) clamps to 0.
    """
    if value is not None and 0.0 <= value <= UINT16_MAX_KNOWN:
        return round(value)
    if value is None or not math.isfinite(value):
        return UINT16_UNKNOWN
    return 0 if value < 0.0 else UINT16_MAX_KNOWN
