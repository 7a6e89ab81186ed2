"""The powerplant: throttle in, thrust along body x and the engine's state rates out.

``propulsion`` chooses the model per profile (the book's constant static thrust, or
a piston engine on a fixed-pitch propeller) and is what the derivative calls;
``engine`` is the IO-320's brake torque from the power setting, shaft speed and
air; ``propeller`` the thrust and absorbed torque from the C_T(J), C_P(J) tables.
May import ``sitl.model.layout``, ``sitl.environment.atmosphere``,
``sitl.constants`` and ``sitl.compile``.
"""
