"""The built-in autopilot's control: attitude and energy laws, guidance, take-off, landing.

Owns the pure control laws (roll, pitch, yaw, TECS) on an ``Estimate`` and targets,
L1 guidance, and the runway take-off and landing sequences. May import
``sitl.autopilot.params``, ``sitl.autopilot.estimator`` (the ``Estimate``),
``sitl.model.state`` (``Controls``), ``sitl.frames``, ``sitl.geodesy``,
``sitl.constants`` and ``sitl.compile``.
"""
