"""PX4's simulator link: lockstep HIL over TCP 4560+N (or serial), both sides.

Owns the HIL message conversions (SI readings <-> MAVLink fields), the frame codec,
the link, the ``sitl fly --autopilot px4`` runner, the built-in autopilot as a
separate process that speaks PX4's side, and ``--px4 BUILD_DIR`` (PX4 started and
flown through a mission: ``launch``, ``mission_link``). May import
``bridge.mavlink``, ``bridge.run``, ``bridge.recording``, ``bridge.vehicle`` (mission
items on the wire), ``bridge.ardupilot.mission_link`` (the MAVLink driver PX4's
extends) and ``sitl``.
"""
