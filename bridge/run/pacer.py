"""Pacing against the wall clock: simulated (or recorded) time at ``speed`` x real time.

Every runner and replay holds its clock with a ``Pacer``: the built-in runner and
PX4's runner after each physics step, the stream of a recording to a ground
station before each frame, the tests' vehicle harness. Time is the runner's
policy: the physics never waits.

The pacer anchors a wall instant (``time.monotonic``) to a simulated one and says
when a later simulated time is due. Behind the wall clock by more than
``max_lag_s`` (a stall: a compile, a slow disk, a suspended process) it re-anchors
instead of running flat out to catch up, so a stall never becomes a burst;
``max_lag_s`` inf keeps the pace of the record at any cost (the stream catches up).
"""

import math
import time
from collections.abc import Callable

# Sleep only when ahead of the wall clock by more than this [s] (a shorter sleep
# costs more than it keeps); behind by more than MAX_LAG_S [s]: re-anchor.
MIN_SLEEP_S = 0.002
MAX_LAG_S = 0.25


class Pacer:
    """Holds a simulated clock to ``speed`` times the wall clock (inf: never waits)."""

    def __init__(
        self, speed: float, *, max_lag_s: float = MAX_LAG_S, min_sleep_s: float = MIN_SLEEP_S
    ) -> None:
        """``speed`` > 0 (math.inf: as fast as possible); anchored at once to 0 s."""
        if not speed > 0.0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.speed = speed
        self.max_lag_s = max_lag_s
        self.min_sleep_s = min_sleep_s
        self.paced = math.isfinite(speed)
        self.wall0 = time.monotonic()
        self.sim0 = 0.0

    def start(self, sim_s: float) -> None:
        """Anchor the clocks: simulated ``sim_s`` [s] is due now."""
        self.wall0, self.sim0 = time.monotonic(), sim_s

    def due(self, sim_s: float) -> float:
        """The wall instant [s, time.monotonic] at which ``sim_s`` [s] is due.

        Re-anchors first when that instant lies more than ``max_lag_s`` in the past
        (then it is now). Unpaced (speed inf): always now.
        """
        if not self.paced:
            return time.monotonic()
        due = self.wall0 + (sim_s - self.sim0) / self.speed
        if time.monotonic() - due > self.max_lag_s:  # behind after a stall: no burst
            self.start(sim_s)
            return self.wall0
        return due

    def now(self) -> float:
        """The simulated time [s] due at the wall clock now (unpaced: the anchor's).

        A playback's clock: what to show now, at ``speed`` x real time from the anchor.
        """
        if not self.paced:
            return self.sim0
        return self.sim0 + (time.monotonic() - self.wall0) * self.speed

    def wait(self, sim_s: float, sleep: Callable[[float], object] = time.sleep) -> None:
        """Until the wall clock reaches ``sim_s`` [s]: ``sleep(seconds)`` once if worth it.

        ``sleep`` may be a link's poll with a timeout (it does useful work while
        waiting); it is called only when ahead by more than ``min_sleep_s``.
        """
        if not self.paced:
            return
        ahead = self.due(sim_s) - time.monotonic()
        if ahead > self.min_sleep_s:
            sleep(ahead)


class WallTicker:
    """Says when ``rate_hz`` of wall time has come round again (a publisher's clock).

    The page and FlightGear are fed at a wall rate, whatever the simulation speed:
    ``due()`` is one ``time.monotonic`` call and a comparison when it is not time
    yet; when it is, the next tick is one period on (one period from now after a stall).
    """

    def __init__(self, rate_hz: float) -> None:
        """``rate_hz`` > 0 ticks per wall second; the first ``due()`` is at once."""
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate must be a finite number > 0 Hz, got {rate_hz}")
        self.period_s = 1.0 / rate_hz
        self.next_s = -math.inf

    def due(self) -> bool:
        """True once per period [s of wall time]."""
        now = time.monotonic()
        if now < self.next_s:
            return False
        late = now - self.next_s >= self.period_s  # (the first call, or a stall)
        self.next_s = now + self.period_s if late else self.next_s + self.period_s
        return True
