"""Case flyers for the batch tests: the real one, and one whose process dies on a case.

``die_on_lost`` is ``bridge.batch.flight.fly_case`` except for a case whose name holds
``LOST``: there the worker process exits at once (``os._exit``), as a worker killed by
the kernel or crashing in native code would, which cannot be caused on purpose
otherwise; and for one whose name holds ``STOPPED``: there it returns None, what
fly_case returns when a signal stopped the flight in the worker (a signal sent to
one worker alone cannot be timed into a flight reliably). Importable by name, so
spawned pool workers and Ray workers can load it.
"""

import os
from collections.abc import Mapping
from typing import Any

from bridge.batch.flight import fly_case

LOST = "lost"
LOST_EXIT_CODE = 17
STOPPED = "stopped"


def die_on_lost(case: Mapping[str, Any]) -> dict[str, Any] | None:
    """fly_case, but the process dies on a case named with LOST (module docstring)."""
    if LOST in case["name"]:
        os._exit(LOST_EXIT_CODE)
    if STOPPED in case["name"]:
        return None
    return fly_case(case)
