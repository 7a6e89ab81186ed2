"""The one clip of sitl: a value limited to a range, for the kernels and for Python.

One law, two ways to call it: ``clip`` compiled, for the kernels (numba inlines it),
and ``clip_python``, the same function uncompiled, for Python code (from Python a
call into compiled code costs several times the clip's two comparisons). Both are
``min(max(value, low), high)`` to the bit: they compare and select and do no
arithmetic, so a NaN passes through and a value equal to a limit keeps its own sign
of zero. May import nothing of sitl but ``sitl.compile``.
"""

from sitl.compile.jit import kernel


def clip_python(value: float, low: float, high: float) -> float:
    """``value`` limited to [low, high] (``low`` below it, then ``high`` above it)."""
    value = low if value < low else value
    return high if value > high else value


clip = kernel(clip_python)
