"""Recorded flights: .tlog files, the recorder, reading them back, replay and reports.

Owns the tlog format, the simulator's part of a recording (ids, channels, config
codec), the recorder, the reader, the physics replay check and the stream to a
ground station, and the report (plots, KML, summary). May import
``bridge.mavlink``, ``bridge.vehicle`` (telemetry builders for replay),
``bridge.run.pacer`` and ``sitl.cursor`` (the stream's pace, the events and
faults in time order) and ``sitl``.
"""
