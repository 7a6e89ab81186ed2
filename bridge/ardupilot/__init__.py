"""ArduPilot's JSON SITL link: our physics as ArduPilot SITL's external model.

``codec`` (servo packets in, JSON replies out, ArduPilot's own north/east law),
``link`` (the UDP socket: one autopilot at a time, bad datagrams counted), ``run``
(``sitl fly --autopilot ardupilot``: the lockstep), ``launch`` (``--ardupilot BIN``:
ArduPlane started, a mission flown). docs/PROTOCOL.md section 6 holds the facts.
May import ``bridge.mavlink``, ``bridge.run``, ``bridge.recording``, ``bridge.px4``
(the world's start) and ``sitl``.
"""
