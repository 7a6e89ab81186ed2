"""A latency line: items stamped with simulated time, read back as they were earlier.

A sensor with latency pushes every truth snapshot it sees and measures the one of
``latency_s`` ago (``sitl.sensors.sensor``). Times [s, simulated].
"""

from bisect import bisect_right
from typing import Generic, TypeVar

# Slack [s] when comparing simulated times: far below any physics step (>= 1e-4 s),
# far above the rounding of steps * dt_s after days of simulated time (~1e-11 s).
TIME_TOLERANCE_S = 1e-9

T = TypeVar("T")


class DelayLine(Generic[T]):
    """Items stamped with simulated time, read back as they were some time ago.

    Two lists, stamps and items: ``at`` is a binary search and one deletion of the
    items it drops.
    """

    def __init__(self) -> None:
        """An empty line."""
        self._times: list[float] = []
        self._items: list[T] = []

    def __len__(self) -> int:
        """Items held."""
        return len(self._times)

    def push(self, time_s: float, item: T) -> None:
        """Add ``item`` stamped ``time_s`` [s] (times must not decrease)."""
        self._times.append(time_s)
        self._items.append(item)

    def at(self, time_s: float) -> T:
        """The newest item stamped at or before ``time_s`` (the oldest if none is).

        Items older than the one returned are dropped: ask with times that do not
        decrease.
        """
        times = self._times
        if not times:
            raise LookupError("the delay line is empty")
        newest = bisect_right(times, time_s + TIME_TOLERANCE_S) - 1
        if newest > 0:
            del times[:newest]
            del self._items[:newest]
        return self._items[0]
