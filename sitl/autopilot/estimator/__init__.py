"""The built-in autopilot's state estimator: sensor readings in, an ``Estimate`` out.

Owns the attitude filter (Mahony), the GPS/baro/airspeed position and velocity
filter and the ``Estimate`` they produce. May import ``sitl.sensors`` (the
readings), ``sitl.frames``, ``sitl.geodesy``, ``sitl.constants`` and
``sitl.compile``.
"""
