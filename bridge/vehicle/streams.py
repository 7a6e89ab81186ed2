"""The vehicle's telemetry streams: which messages each peer gets, how often, when next.

A peer starts with ``DEFAULT_RATES_HZ``; MAV_CMD_SET_MESSAGE_INTERVAL and
REQUEST_DATA_STREAM (``STREAMS``: ArduPilot's stream groups) change its rates, up to
``MAX_RATE_HZ`` (one message per look at the links). HEARTBEAT is separate: 1 Hz
and at once after a mode or arm change (bridge.vehicle.vehicle).

What a rate means when the simulation does not run at real time: a stream of R Hz
is sent at R per simulated second *and* at most R per wall second, the smaller of
the two schedules (``PeerStreams.due``):

- at real time (``--speed 1``) both say the same, and nothing changes: the message is
  sent every 1/R simulated seconds, stamped with that simulated time;
- faster than real time (``--speed N``, ``max``) the wall clock holds a station to
  R per wall second: each frame it gets is the state at that instant, the frames in
  between (it could not use them) are not built nor sent. At ``max`` a station
  asking for ATTITUDE at 10 Hz gets about 10 a wall second, not thousands;
- slower than real time, R per simulated second (there is nothing new to say in
  between; the heartbeat alone keeps 1 Hz of wall time, for the clients' link
  timeouts).

The wall clock's limit is a token bucket per stream (``WallGate``, the generic cell
rate algorithm of ITU-T I.371): it lends up to ``WALL_BURST_S`` of frames ahead,
more than the simulated clock can ever gain on the wall clock at real time (the
pacer re-anchors when behind by more than bridge.run.pacer.MAX_LAG_S and sleeps when
ahead by more than its MIN_SLEEP_S), so at real time it never holds a frame back, and
a paced run's catch-up after a short stall is not thinned either.

The periodic heartbeat is held the same way (1 Hz of wall time at most faster than
real time, and at least slower), and the looks at the links (every ``TICK_S``
simulated) to ``LOOKS_WALL_HZ`` a wall second. Only the periodic messages are
thinned: events (STATUSTEXT, MISSION_ITEM_REACHED, MISSION_CURRENT and HOME_POSITION
on a change, the heartbeat on a mode or arm change), command acks and the mission
and parameter protocols' replies all go out at the next look.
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
# Looks at the links: every TICK_S of simulated time and at most LOOKS_WALL_HZ a wall
# second, ArduPlane's rate for its GCS receive and send tasks (Plane::scheduler_tasks:
# GCS update_receive and update_send at 300 Hz), so a reply within ~3 ms of wall
# time whatever the speed; at real time (TICK_S apart) none is held back.
LOOKS_WALL_HZ = 300.0
LOOK_WALL_S = 1.0 / LOOKS_WALL_HZ
LOOK_KEY = -1  # the looks' key in a WallGate (message ids are >= 0)
# How far [s of frames] a stream may run ahead of its rate per wall second: more
# than the simulated clock gains on the wall clock at real time (bridge.run.pacer:
# MAX_LAG_S 0.25 s behind before it re-anchors, MIN_SLEEP_S 2 ms ahead).
WALL_BURST_S = 1.0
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


class WallGate:
    """At most one frame per interval of wall time per key, ``burst_s`` lent ahead.

    The generic cell rate algorithm: a key's theoretical arrival time advances by
    its interval at every frame let through; a frame is let through unless that
    time lies more than ``burst_s`` ahead of the wall clock.
    """

    def __init__(self, burst_s: float = WALL_BURST_S) -> None:
        """No key has sent yet."""
        self.burst_s = burst_s
        self._arrival_s: dict[int, float] = {}

    def allow(self, key: int, interval_s: float, wall_s: float) -> bool:
        """Whether a frame of ``key`` may go at ``wall_s`` [s]; if so, it is counted."""
        arrival = self._arrival_s.get(key, -math.inf)
        if wall_s < arrival - self.burst_s:
            return False
        self._arrival_s[key] = max(arrival, wall_s) + interval_s
        return True


class PeerStreams:
    """What the vehicle keeps per peer: its message intervals, next due times, wall gate."""

    def __init__(self) -> None:
        """Start with the default rates."""
        self.interval_s: dict[int, float] = {m: 1.0 / hz for m, hz in DEFAULT_RATES_HZ.items()}
        self.due_s: dict[int, float] = {m: 0.0 for m in DEFAULT_RATES_HZ}
        self.gate = WallGate()
        self.is_gcs = False
        self.greeted = False  # sent its first heartbeat

    def due(self, now_s: float, wall_s: float) -> list[int]:
        """The messages to send now, their next due times advanced.

        Due on the simulated clock ``now_s`` [s] and let through by the wall clock
        ``wall_s`` [s] (module docstring). The next due time is one interval on (after
        a slow tick, one interval from now: no burst).
        """
        out: list[int] = []
        for msg_id, due in self.due_s.items():
            if now_s < due:
                continue
            interval = self.interval_s[msg_id]
            next_due = now_s + interval if due <= 0.0 else due + interval
            self.due_s[msg_id] = next_due if next_due >= now_s else now_s + interval
            if self.gate.allow(msg_id, interval, wall_s):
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
