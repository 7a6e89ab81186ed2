"""How the numeric kernels are compiled: numba's JIT, ahead of time, or plain Python.

``jit.kernel`` decides once per process; ``build`` makes the ahead-of-time module
with numba.pycc from the signatures a ``workload`` exercises (``python -m sitl.aot
build``). numba.pycc is deprecated upstream: when a numba release removes it, the
build fails (``from numba.pycc import CC`` raises ImportError in the build process),
the install still succeeds with a warning (setup.py, sitl/_aot/BUILD-FAILED.txt) and
every kernel runs on the JIT with its disk cache (the same bits, more memory).
pyproject.toml bounds numba above, to the minor releases the build was checked with:
raise the bound only after ``python -m sitl.aot build`` and tests/build/ pass with the
new release. May import nothing of sitl but ``sitl.compile``
itself (the build imports every sitl module to find the kernels).
"""
