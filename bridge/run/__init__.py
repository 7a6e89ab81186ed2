"""The ``sitl fly`` runners' shared parts: services, progress, summaries, the runner.

Owns the ``Service`` protocol the runner calls on its edges, the one pacer against
the wall clock, the event cursor the services read events with, the progress line,
the outcome and summary of a run, and the built-in autopilot's runner. May import
``bridge.mavlink``, ``bridge.vehicle``, ``bridge.recording`` and ``sitl``; its
``service``, ``pacer`` and ``cursor`` import nothing of ``bridge``, so that the
links and the recorder use them without a circle.
"""
