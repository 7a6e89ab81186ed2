"""How far a reader has got in a list of events in time order.

The autopilot and the world append their events (``AutopilotEvent``, ``WorldEvent``)
to lists that only grow; every reader of them keeps an ``EventCursor`` per list and
takes what is ``new`` after each step: the autopilot itself on its mission
executor's events, and in ``bridge/`` every service that reports them (the
vehicle's STATUSTEXTs, the recorder, MQTT, the progress lines). The replay walks
the recorded faults, sorted by time, with one and injects what is ``due``. A bottom
module: it imports nothing of sitl.
"""

from collections.abc import Sequence
from typing import Generic, Protocol, TypeVar


class Timed(Protocol):
    """An event: something with a simulated time [s]."""

    @property
    def time_s(self) -> float:
        """When it happens [s, simulated]."""
        ...


E = TypeVar("E", bound=Timed)


class EventCursor(Generic[E]):
    """A position in a time-ordered list of events (the list is passed to every call)."""

    def __init__(self) -> None:
        """At the start: every event of the list is still to come."""
        self.position = 0

    def has_new(self, events: Sequence[E]) -> bool:
        """Whether ``events`` holds any after the position."""
        return len(events) > self.position

    def new(self, events: Sequence[E]) -> Sequence[E]:
        """The events after the position (appended since the last look); moves past them."""
        fresh = events[self.position :]
        self.position = len(events)
        return fresh

    def skip(self, events: Sequence[E]) -> None:
        """Move past every event there is now (they are not to be reported)."""
        self.position = len(events)

    def due(self, events: Sequence[E], time_s: float, slack_s: float = 0.0) -> Sequence[E]:
        """The events after the position at or before ``time_s + slack_s`` [s]; moves past them.

        ``events`` is sorted by time: the first one not due ends the walk.
        """
        limit = time_s + slack_s
        start = end = self.position
        while end < len(events) and events[end].time_s <= limit:
            end += 1
        self.position = end
        return events[start:end]
