"""Aircraft profiles: the TOML files under ``data/``, their schema and loading.

Owns the number-with-unit-and-source schema, the validated ``Aircraft`` a profile
loads into, its landing gear section (``gear``), and the actuator channel map
(autopilot outputs -> normalised controls) that each profile declares. May import
``sitl.constants``, ``sitl.frames``, ``sitl.limits``, ``sitl.compile`` and ``sitl.model`` (the
layouts and the gear's parameters).
"""
