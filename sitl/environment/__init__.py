"""The world the aircraft flies in: air, wind, turbulence and the magnetic field.

Owns the ISA 1976 and the book's atmosphere, the ``Environment`` the derivative
reads (``conditions``), steady wind, Dryden turbulence and gusts, and the World
Magnetic Model with its coefficients under ``data/``. May import ``sitl.frames``,
``sitl.geodesy``, ``sitl.constants``, ``sitl.frozen``, ``sitl.compile`` and
``sitl.model.layout`` (the environment vector's layout); nothing else of sitl.
"""
