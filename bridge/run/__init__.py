"""The ``sitl fly`` runners' shared parts: services, progress, summaries, the runner.

Owns the ``Service`` protocol the runner calls on its edges, the one pacer against
the wall clock, the event cursor the services read events with, the progress line,
the outcome and summary of a run, the built-in autopilot's runner, and what the
external autopilots' launchers share (``hooks``, ``child``: the autopilot's process
group, ``launched``: the flight on it and its report). May import
``bridge.mavlink``, ``bridge.vehicle``, ``bridge.recording`` and ``sitl``; its
``service``, ``pacer`` and ``cursor`` import nothing of ``bridge``, so that the
links and the recorder use them without a circle.
"""
