"""Saturation, written once: the clip and the anti-windup integrator of the control laws.

Both are kernels, so the compiled laws call them (and numba inlines them) and Python
calls them too. ``clip`` compares and selects, it does no arithmetic: a NaN passes
through, and a value equal to a limit keeps its own sign of zero.
"""

from sitl.compile.jit import kernel


@kernel
def clip(value: float, low: float, high: float) -> float:
    """``value`` limited to [low, high] (``low`` below it, then ``high`` above it)."""
    value = low if value < low else value
    return high if value > high else value


@kernel
def integrate(
    integrator: float, increment: float, output: float, low: float, high: float, limit: float
) -> float:
    """An integrator after ``increment``, clipped to [-limit, limit], with anti-windup.

    ``output`` is the unclipped output the integrator feeds and [low, high] its
    travel: while the output sits at a limit and the increment would push it further,
    the integrator does not move.
    """
    if (output >= high and increment > 0.0) or (output <= low and increment < 0.0):
        return integrator
    return clip(integrator + increment, -limit, limit)
