"""The vehicle's telemetry streams: which messages each peer gets, how often, when next.

Rates are per simulated second. A peer starts with ``DEFAULT_RATES_HZ``;
MAV_CMD_SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM (``STREAMS``: ArduPilot's
stream groups) change its rates, up to ``MAX_RATE_HZ`` (one message per look at the
links). HEARTBEAT is separate: 1 Hz and at once after a mode or arm change
(bridge.vehicle.vehicle).
"""

import math

from bridge.mavlink.dialect import mavlink

M = mavlink
# Default rates [Hz], near ArduPlane's SRx_ defaults and what MAVSDK and QGC ask for;
# HEARTBEAT is separate (1 Hz and on change).
DEFAULT_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: 2.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.2,
}
HEARTBEAT_S = 1.0  # simulated seconds, and wall seconds at most (clients' link timeouts)
TICK_S = 0.01  # simulated seconds between looks at the links (100 Hz)
MAX_RATE_HZ = 1.0 / TICK_S  # one message per tick at most
# REQUEST_DATA_STREAM's stream ids -> the messages ArduPilot puts in them.
STREAMS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        M.MAVLINK_MSG_ID_GPS_RAW_INT,
        M.MAVLINK_MSG_ID_MISSION_CURRENT,
        M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
    ),
    M.MAV_DATA_STREAM_POSITION: (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (M.MAVLINK_MSG_ID_BATTERY_STATUS,),
}
STREAMS[M.MAV_DATA_STREAM_ALL] = tuple(m for ids in STREAMS.values() for m in ids)


class PeerStreams:
    """What the vehicle keeps per peer: its message intervals and next due times."""

    def __init__(self) -> None:
        """Start with the default rates."""
        self.interval_s: dict[int, float] = {m: 1.0 / hz for m, hz in DEFAULT_RATES_HZ.items()}
        self.due_s: dict[int, float] = {m: 0.0 for m in DEFAULT_RATES_HZ}
        self.is_gcs = False
        self.greeted = False  # sent its first heartbeat

    def due(self, now_s: float) -> list[int]:
        """The messages due at ``now_s`` [s], their next due times advanced.

        The next due time is one interval on (after a slow tick, one interval from
        now: no burst).
        """
        out: list[int] = []
        for msg_id, due in self.due_s.items():
            if now_s < due:
                continue
            interval = self.interval_s[msg_id]
            next_due = now_s + interval if due <= 0.0 else due + interval
            self.due_s[msg_id] = next_due if next_due >= now_s else now_s + interval
            out.append(msg_id)
        return out

    def start(self, msg_id: int, interval_s: float, now_s: float) -> None:
        """Send ``msg_id`` every ``interval_s`` [s], the first at ``now_s`` [s]."""
        self.interval_s[msg_id] = interval_s
        self.due_s[msg_id] = now_s

    def stop(self, msg_id: int) -> None:
        """Stop sending ``msg_id``."""
        self.due_s.pop(msg_id, None)
        self.interval_s.pop(msg_id, None)


def interval_for(msg_id: int, interval_us: float) -> float | None:
    """SET_MESSAGE_INTERVAL's ``interval_us`` [us; 0 default, -1 off] -> interval [s].

    None: off (or 0 for a message without a default rate); NaN: refused (below -1 or
    between -1 and 0). Positive intervals are raised to 1 / ``MAX_RATE_HZ``.
    """
    if interval_us == -1.0:
        return None
    if interval_us == 0.0:
        hz = DEFAULT_RATES_HZ.get(msg_id)
        return None if hz is None else 1.0 / hz
    if interval_us > 0.0:
        return max(interval_us * 1.0e-6, 1.0 / MAX_RATE_HZ)
    return math.nan
