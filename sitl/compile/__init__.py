"""How the numeric kernels are compiled: numba's JIT, ahead of time, or plain Python.

``jit.kernel`` decides once per process; ``build`` makes the ahead-of-time module
with numba.pycc from the signatures a ``workload`` exercises (``python -m sitl.aot
build``). numba.pycc is deprecated upstream: when a numba release removes it, the
build reports that it failed, the install still succeeds, and every kernel runs on
the JIT with its disk cache (the same bits, more memory); pin numba below that
release to keep the AOT module. May import nothing of sitl but ``sitl.compile``
itself (the build imports every sitl module to find the kernels).
"""
