"""The ``sitl fly`` runners' shared parts: services, progress, summaries, the runner.

Owns the ``Service`` protocol the runner calls on its edges, the progress line,
the outcome and summary of a run, and the built-in autopilot's runner. May import
``bridge.mavlink``, ``bridge.vehicle``, ``bridge.recording`` and ``sitl``.
"""
