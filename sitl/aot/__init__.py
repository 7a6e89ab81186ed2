"""``python -m sitl.aot build | status``: the command's stable name (see ``sitl.compile``).

The module it builds, ``sitl/_aot/k_<digest>``, lets a process run every kernel
compiled without importing numba (``sitl.compile.jit`` chooses it when its digest
matches the sources). ``pip install`` builds it (setup.py); build it by hand after an
edit. The code is in ``sitl.compile``; this package only keeps the command's name.
"""
