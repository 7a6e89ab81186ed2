"""Our vehicle as a real ``sitl fly --autopilot builtin`` process, for the client tests.

``SitlVehicle(["--sdk", f"udpout:127.0.0.1:{port}", ...], air_start=True)`` starts
``sitl fly --autopilot builtin [--air-start] ARGS`` and waits until it flies: until
it prints its first event (``t 1.0 s: mode LOITER (start)``), which comes after the
first physics steps, so a slow start (imports, numba's cache) is over before a
client starts its wall-clock timeouts. Its output lines and ``stop()`` (SIGTERM:
the runner's clean stop, services closed, summary printed) are a LineProcess's.
``free_udp_port()`` gives a port no socket on 127.0.0.1 holds right now, for a
client that listens (udpin) and a vehicle that sends to it (udpout), as PX4 and our
runner do on 14540/14550; never those ports.
"""

import socket
import sys
from collections.abc import Sequence

from clients.line_process import LineProcess

SITL = [sys.executable, "-m", "bridge.cli"]
START_TIMEOUT_S = 180.0  # wall: imports and a cold numba cache on a busy machine
FIRST_EVENT = r"^t +[0-9.]+ s: "  # bridge.run.builtin's event lines


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago (bound to 0, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class SitlVehicle(LineProcess):
    """A ``sitl fly`` process and its output lines (module docstring)."""

    def __init__(self, args: Sequence[str], *, air_start: bool = True) -> None:
        """Start it and wait for its first event."""
        start = ["--air-start"] if air_start else []
        super().__init__(
            [*SITL, "fly", "--autopilot", "builtin", *start, *args],
            name="sitl fly",
            env={"COLUMNS": "120"},
        )
        self.wait_for(FIRST_EVENT, START_TIMEOUT_S)
        self.ready_s = self.line_time(FIRST_EVENT)

    def __enter__(self) -> "SitlVehicle":
        """The process."""
        return self

    def __exit__(self, *exc: object) -> None:
        """``stop()``."""
        self.stop()
