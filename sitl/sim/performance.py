"""Flight performance of a profile: stall speed, maximum level speed, climb rate.

The definitions match tests/jsbsim_reference.py, so the figures compare one to one
with JSBSim's c172p:
- stall speed: the TAS of steady level flight at the angle of attack of maximum
  lift (power on: throttle and elevator hold altitude);
- maximum level speed: steady level flight at full throttle (the fast branch);
- climb rate: steady straight climb at full throttle at a calibrated airspeed.
"""

import math

import numpy as np

from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.model import aerodynamics
from sitl.profile.aircraft import AircraftProfile
from sitl.sim.trim import Trim, TrimError, trim

__all__ = ["TrimError", "alpha_of_max_lift_rad", "climb", "max_level_speed", "stall"]

_ALPHA_SCAN_RAD = np.radians(np.arange(0.0, 30.0, 0.01))


def alpha_of_max_lift_rad(aircraft: AircraftProfile) -> float:
    """Angle of attack [rad] of maximum C_L (elevator 0, no pitch rate)."""
    a = aircraft.pack()
    lift = [aerodynamics.lift_coefficient(a, alpha, 0.0, 0.0) for alpha in _ALPHA_SCAN_RAD]
    return float(_ALPHA_SCAN_RAD[int(np.argmax(lift))])


def stall(aircraft: AircraftProfile, environment: Environment, alt_m: float) -> Trim:
    """Steady level flight at the angle of attack of maximum lift (power-on 1-g stall)."""
    alpha = alpha_of_max_lift_rad(aircraft)
    return trim(aircraft, environment, alt_m=alt_m, alpha_rad=alpha, gamma_rad=0.0,
                guess={"airspeed": 30.0, "throttle": 0.5})  # fmt: skip


def max_level_speed(aircraft: AircraftProfile, environment: Environment, alt_m: float) -> Trim:
    """Steady level flight at full throttle, the fast solution."""
    return trim(aircraft, environment, alt_m=alt_m, throttle=1.0, gamma_rad=0.0,
                guess={"airspeed": 80.0, "alpha": 0.0})  # fmt: skip


def climb(
    aircraft: AircraftProfile, environment: Environment, alt_m: float, calibrated_mps: float
) -> Trim:
    """Steady straight climb at full throttle at a calibrated airspeed [m/s]."""
    model = atmosphere.ATMOSPHERE_MODELS[environment.atmosphere]
    temperature, pressure, _ = atmosphere.air(model, alt_m)
    tas = atmosphere.true_airspeed_from_calibrated_mps(calibrated_mps, temperature, pressure)
    return trim(aircraft, environment, alt_m=alt_m, airspeed_mps=tas, throttle=1.0,
                guess={"gamma": math.radians(5.0)})  # fmt: skip
