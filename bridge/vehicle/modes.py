"""Who the vehicle says it is, and every encoding of a flight mode on the wire.

Identities (HEARTBEAT.autopilot; docs/PROTOCOL.md section 2):

| identity    | autopilot            | custom_mode            | who works                    |
|-------------|----------------------|------------------------|------------------------------|
| ``ardupilot`` (default) | ARDUPILOTMEGA 3 | ArduPlane's numbers | QGC, MAVProxy and MAVSDK  |
| ``generic`` | GENERIC 0            | ArduPlane's numbers    | MAVProxy                     |
| ``px4``     | PX4 12               | PX4 main/sub mode      | QGC and MAVSDK               |

Only the ArduPilot identity lets all three arm, change mode, upload and start a
mission and RTL, hence the default.

A mode change arrives as DO_SET_MODE (176) ArduPilot style (p1 = 1, p2 = mode), PX4
style (p1 = 1, p2 = main mode, p3 = sub mode), DO_SET_MODE with a MAV_MODE base mode
only (pymavlink's set_mode_manual/fbwa), or legacy SET_MODE (11). ``decode_mode``
reads every one of them into the autopilot's ``Mode`` (None: no such mode here).
"""

import math
from dataclasses import dataclass

from bridge.mavlink.dialect import mavlink
from sitl.autopilot.modes import Mode

CUSTOM_MODE_ENABLED = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED  # 1
FLAG_TEST = mavlink.MAV_MODE_FLAG_TEST_ENABLED  # 2
FLAG_AUTO = mavlink.MAV_MODE_FLAG_AUTO_ENABLED  # 4
FLAG_GUIDED = mavlink.MAV_MODE_FLAG_GUIDED_ENABLED  # 8
FLAG_STABILIZE = mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED  # 16
FLAG_MANUAL = mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED  # 64
FLAG_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # 128

# PX4 main modes and AUTO sub modes (PX4 src/modules/commander/px4_custom_mode.h).
PX4_MAIN_MANUAL = 1
PX4_MAIN_ALTCTL = 2
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_MAIN_ACRO = 5
PX4_MAIN_OFFBOARD = 6
PX4_MAIN_STABILIZED = 7
PX4_SUB_TAKEOFF = 2
PX4_SUB_LOITER = 3
PX4_SUB_MISSION = 4
PX4_SUB_RTL = 5
PX4_SUB_LAND = 6

PX4_OF_MODE: dict[Mode, tuple[int, int]] = {
    Mode.MANUAL: (PX4_MAIN_MANUAL, 0),
    Mode.STABILIZE: (PX4_MAIN_STABILIZED, 0),
    Mode.FBWA: (PX4_MAIN_ALTCTL, 0),
    Mode.AUTO: (PX4_MAIN_AUTO, PX4_SUB_MISSION),
    Mode.RTL: (PX4_MAIN_AUTO, PX4_SUB_RTL),
    Mode.LOITER: (PX4_MAIN_AUTO, PX4_SUB_LOITER),
    Mode.TAKEOFF: (PX4_MAIN_AUTO, PX4_SUB_TAKEOFF),
    Mode.GUIDED: (PX4_MAIN_AUTO, PX4_SUB_LOITER),  # PX4 holds at a reposition point
}
MODE_OF_PX4: dict[tuple[int, int], Mode] = {
    (PX4_MAIN_MANUAL, 0): Mode.MANUAL,
    (PX4_MAIN_STABILIZED, 0): Mode.STABILIZE,
    (PX4_MAIN_ALTCTL, 0): Mode.FBWA,
    (PX4_MAIN_POSCTL, 0): Mode.FBWA,
    (PX4_MAIN_ACRO, 0): Mode.MANUAL,
    (PX4_MAIN_OFFBOARD, 0): Mode.GUIDED,
    (PX4_MAIN_AUTO, PX4_SUB_MISSION): Mode.AUTO,
    (PX4_MAIN_AUTO, PX4_SUB_RTL): Mode.RTL,
    (PX4_MAIN_AUTO, PX4_SUB_LOITER): Mode.LOITER,
    (PX4_MAIN_AUTO, PX4_SUB_TAKEOFF): Mode.TAKEOFF,
}
AUTO_MODES = frozenset({Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.TAKEOFF})
GUIDED_MODES = AUTO_MODES | {Mode.GUIDED}


@dataclass(frozen=True)
class Identity:
    """What HEARTBEAT says: MAV_AUTOPILOT, firmware version, whether seq 0 is home."""

    name: str
    autopilot: int
    flight_sw_version: int  # major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE
    home_at_seq0: bool
    px4_modes: bool


FIRMWARE_OFFICIAL = mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL  # 255
IDENTITIES = {
    # ArduPlane 4.5.7: a version QGC, MAVProxy and MAVSDK know (their feature checks)
    "ardupilot": Identity(
        "ardupilot",
        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
        (4 << 24) | (5 << 16) | (7 << 8) | FIRMWARE_OFFICIAL,
        home_at_seq0=True,
        px4_modes=False,
    ),
    "generic": Identity(
        "generic",
        mavlink.MAV_AUTOPILOT_GENERIC,
        (1 << 24) | FIRMWARE_OFFICIAL,
        home_at_seq0=False,
        px4_modes=False,
    ),
    # PX4 v1.17.0, the version docs/PROTOCOL.md was checked against
    "px4": Identity(
        "px4",
        mavlink.MAV_AUTOPILOT_PX4,
        (1 << 24) | (17 << 16) | FIRMWARE_OFFICIAL,
        home_at_seq0=False,
        px4_modes=True,
    ),
}


def identity_named(name: str) -> Identity:
    """The identity called ``name``; ValueError naming the known ones."""
    try:
        return IDENTITIES[name]
    except KeyError:
        raise ValueError(f"identity {name!r}: one of {', '.join(IDENTITIES)}") from None


def custom_mode(identity: Identity, mode: Mode) -> int:
    """HEARTBEAT.custom_mode of ``mode``."""
    if identity.px4_modes:
        main, sub = PX4_OF_MODE[mode]
        return (main << 16) | (sub << 24)
    return int(mode)


def base_mode(mode: Mode, armed: bool) -> int:
    """HEARTBEAT.base_mode flags as ArduPlane sets them for ``mode``."""
    flags = CUSTOM_MODE_ENABLED | FLAG_MANUAL
    if mode is not Mode.MANUAL:
        flags |= FLAG_STABILIZE
    if mode in GUIDED_MODES:
        flags |= FLAG_GUIDED
    if mode in AUTO_MODES:
        flags |= FLAG_AUTO
    if armed:
        flags |= FLAG_ARMED
    return flags


def _from_arduplane(number: int) -> Mode | None:
    try:
        return Mode(number)
    except ValueError:
        return None


def _whole(value: float) -> int:
    """A command parameter as an integer; NaN (MAVSDK's "unset") and infinities as 0."""
    return int(value) if math.isfinite(value) else 0


def decode_px4(main: int, sub: int) -> Mode | None:
    """A PX4 main/sub mode as our Mode (None: none here)."""
    return MODE_OF_PX4.get((main, sub if main == PX4_MAIN_AUTO else 0))


def decode_mode(identity: Identity, base: float, custom: float, sub: float = 0.0) -> Mode | None:
    """The Mode asked by DO_SET_MODE (p1 base, p2 custom, p3 sub) or SET_MODE (no sub).

    With the custom flag: the PX4 identity reads PX4 main/sub modes; the others read
    ArduPlane numbers, and PX4's encoding too when it cannot be ArduPlane's (a sub
    mode given, or main mode AUTO 4, which ArduPlane has no use for here). Without
    it: the base mode's flags (AUTO, GUIDED, STABILIZE, MANUAL) as ArduPilot reads
    MAV_MODE.
    """
    base_i, custom_i, sub_i = _whole(base), _whole(custom), _whole(sub)  # (NaN: unset, 0)
    if base_i & CUSTOM_MODE_ENABLED:
        if identity.px4_modes:
            return decode_px4(custom_i, sub_i)
        if sub_i != 0 or custom_i == PX4_MAIN_AUTO:
            return decode_px4(custom_i, sub_i)
        return _from_arduplane(custom_i)
    if base_i & FLAG_AUTO:
        return Mode.AUTO
    if base_i & FLAG_GUIDED:
        return Mode.GUIDED
    if base_i & FLAG_STABILIZE:
        return Mode.FBWA
    if base_i & FLAG_MANUAL:
        return Mode.MANUAL
    return None


def decode_set_mode_message(identity: Identity, base: int, custom: int) -> Mode | None:
    """Legacy SET_MODE: base_mode and a 32-bit custom_mode (PX4: main << 16 | sub << 24)."""
    if int(base) & CUSTOM_MODE_ENABLED and identity.px4_modes:
        return decode_px4((custom >> 16) & 0xFF, (custom >> 24) & 0xFF)
    return decode_mode(identity, base, float(custom), 0.0)
