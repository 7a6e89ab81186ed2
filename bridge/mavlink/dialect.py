"""The one pymavlink dialect of ``bridge/``: MAVLink 2, ``ardupilotmega``.

Every link imports ``mavlink`` (the dialect module: message classes, enums, the
parser) and ``mavutil`` from here, never from pymavlink. ``ardupilotmega`` because
the vehicle speaks to ground stations that fly ArduPilot (QGC, MAVProxy, MAVSDK
with an ArduPlane identity) and its recordings are read by ArduPilot's tools; it
includes ``common`` unchanged (the same message ids, fields and CRC_EXTRA bytes),
so PX4's simulator link, which uses only ``common`` messages, frames and parses
the same bytes with it. The one difference for that link: a message id that only
ArduPilot defines parses as a message (which the link counts as foreign) rather
than as an unknown id.

pymavlink picks MAVLink 1 or 2 from the environment variable ``MAVLINK20`` when
``mavutil`` is first imported (its default dialect and the tlog reader follow it):
it is set here, once, before any pymavlink import, unless the caller has set it.
"""

import os
from types import ModuleType

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink

DIALECT = mavlink.DIALECT  # "ardupilotmega": the name mavutil.mavlink_connection takes


def mavutil() -> ModuleType:
    """The module ``pymavlink.mavutil`` (URL connections, the tlog reader), imported lazily.

    Only the tlog reader and the stream to a ground station need it; it imports
    numpy and pymavlink's expression tools, which the links do without.
    """
    from pymavlink import mavutil as module

    return module


__all__ = ["DIALECT", "mavlink", "mavutil"]
