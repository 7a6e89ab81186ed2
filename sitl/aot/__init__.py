"""Ahead-of-time compilation of the kernels (numba.pycc): ``python -m sitl.aot build``.

The module it builds, ``sitl/_aot/k_<digest>``, lets a process run every kernel
compiled without importing numba (sitl.jit chooses it when its digest matches the
sources). ``pip install`` builds it (setup.py); build it by hand after an edit.
"""
