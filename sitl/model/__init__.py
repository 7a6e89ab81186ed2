"""The aircraft model: the state, its derivative and everything inside it.

Owns the state and control layouts, the pure derivative ``dynamics.derivatives``
(propulsion -> aerodynamics -> landing gear -> rigid body -> attitude kinematics ->
navigator), the integrators, the gear's loads and the ground contact events
(``gear``, ``contact``), and what is read off a state (outputs, truth). No clocks,
no I/O, no randomness. May import ``sitl.frames``, ``sitl.geodesy``,
``sitl.limits``, ``sitl.constants``, ``sitl.frozen``, ``sitl.compile``,
``sitl.environment`` and ``sitl.profile``; nothing above them.
"""
