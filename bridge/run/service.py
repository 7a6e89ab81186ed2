"""What the ``sitl fly`` runner calls on its edges: the Service protocol.

The runner steps a ``sitl.autopilot.flight.loop.FlightLoop`` and, after every physics
step, calls ``after_step(loop)`` on each service (the MAVLink vehicle, the recorder,
the MQTT publisher). A service reads what it needs from the loop (``time_s``,
``truth``, ``estimate``, ``controls``, ``autopilot``, ``world``), rate-limits itself
on simulated time, never blocks (sockets are non-blocking, queues bounded), and
gives its commands to ``loop.autopilot`` or ``loop.world``; they act from the next
step on. ``close()`` flushes and releases everything; the runner calls it once, also
after Ctrl-C or a crash.
"""

from typing import Protocol

from sitl.autopilot.flight.loop import FlightLoop


class Service(Protocol):
    """An edge the runner serves after every physics step."""

    def after_step(self, loop: FlightLoop) -> None:
        """Look at the loop after a step: send what is due, apply what arrived."""
        ...

    def close(self) -> None:
        """Flush and release (sockets, files, threads); called once."""
        ...
