"""The built-in autopilot as a MAVLink vehicle for ground stations and SDKs.

Owns the vehicle (heartbeat, streams, links), its commands, flight-mode encodings,
telemetry messages, and the mission and parameter protocols. May import
``bridge.mavlink``, ``sitl.cursor`` (the events it reports) and ``sitl``.
"""
