"""The simulation around the model: the step, the world, failures, start conditions.

Owns the ordered physics step (``simulation``), the ``World`` (one aircraft with its
air, ground, sensors and failures), fault injection, trim, the rest on the gear
(``resting``) and performance, and open-loop runs. The clock is the caller's:
nothing here sleeps or reads wall time.
May import every other sitl package except ``sitl.autopilot``.
"""
