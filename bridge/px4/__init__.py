"""PX4's simulator link: lockstep HIL over TCP 4560+N (or serial), both sides.

Owns the HIL message conversions (SI readings <-> MAVLink fields), the frame codec,
the link, the ``sitl fly --autopilot px4`` runner, and the built-in autopilot as a
separate process that speaks PX4's side. May import ``bridge.mavlink``,
``bridge.run``, ``bridge.recording`` and ``sitl``.
"""
