"""The anti-windup integrator of the control laws, written once.

A kernel, so the compiled laws call it (and numba inlines it) and Python calls it
too. The clip it ends with is sitl's one clip (``sitl.limits.clip``).
"""

from sitl.compile.jit import kernel
from sitl.limits import clip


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
