"""The built-in autopilot's state estimator: sensor readings in, an ``Estimate`` out.

Owns the ``Estimate`` (``estimate``), the reading dispatch (``estimator.Estimator``),
the attitude filter (``attitude``, Mahony), the GPS-compensated gravity
(``gps_gravity``), the position and velocity filter (``position``), air data
(``air_data``: pressure altitude, airspeeds, wind), the tuning (``config``) and the
small vector kernels (``geometry``). May import ``sitl.sensors`` (the readings),
``sitl.model.truth`` and ``sitl.model.navigator`` (gravity), ``sitl.environment``,
``sitl.frames``, ``sitl.geodesy``, ``sitl.limits``, ``sitl.constants`` and
``sitl.compile``.
"""

from sitl.autopilot.estimator.config import EstimatorConfig
from sitl.autopilot.estimator.estimate import Estimate
from sitl.autopilot.estimator.estimator import Estimator

__all__ = ["Estimate", "Estimator", "EstimatorConfig"]
