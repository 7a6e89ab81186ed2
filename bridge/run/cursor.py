"""The event cursor the services read events with: ``sitl.cursor``'s, one for both halves.

The autopilot reads its mission executor's events with the same cursor, so it lives
at the bottom of ``sitl`` (bridge imports sitl, never the reverse); the services of
``bridge`` import it from here or from there alike.
"""

from sitl.cursor import EventCursor, Timed

__all__ = ["EventCursor", "Timed"]
