"""The built-in autopilot's control: attitude and energy laws, guidance, take-off, landing.

Owns the pure control laws on an ``Estimate`` and targets (``attitude``: roll, pitch,
yaw; ``tecs``: altitude and airspeed; ``limits``: their anti-windup integrator;
``law_params``: the params as the laws' array), L1 guidance, and the runway take-off
and landing sequences. May import ``sitl.autopilot.params``,
``sitl.autopilot.estimator`` (the ``Estimate``), ``sitl.model.state``
(``Controls``), ``sitl.frames``, ``sitl.geodesy``, ``sitl.limits`` (the one clip),
``sitl.constants``, ``sitl.frozen`` and ``sitl.compile``.
"""
