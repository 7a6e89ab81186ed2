"""Ground truth at an instant: everything a sensor model may measure, in SI and frames.

Sensors (sitl.sensors) read only this snapshot, never the simulator, so that each
can be tested on a hand-made Truth and the physics knows nothing of them.
"""

import math
from dataclasses import dataclass

import numpy as np

from sitl import frames, frozen
from sitl.compile.jit import kernel
from sitl.environment import atmosphere
from sitl.model import dynamics
from sitl.model.layout import (
    E_ATMOSPHERE,
    E_GROUND_ALT,
    E_WIND_D,
    E_WIND_E,
    E_WIND_N,
    NO_GROUND_ALT_M,
    X_ALT,
    X_LAT,
    X_LON,
    X_P,
    X_Q,
    X_Q0,
    X_Q1,
    X_Q2,
    X_Q3,
    X_R,
    X_U,
    X_V,
    X_W,
)


@kernel
def _measurable(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[
    tuple[float, float, float], tuple[float, float, float], float, float, float, float, float
]:
    """(specific force FRD, velocity NED, pressure, temperature, density, TAS, impact pressure)."""
    force = dynamics.specific_force_mps2(x, u, a, e)
    velocity, pressure, temperature, density, airspeed, impact = _air_data(x, e)
    return force, velocity, pressure, temperature, density, airspeed, impact


@kernel
def _air_data(
    x: np.ndarray, e: np.ndarray
) -> tuple[tuple[float, float, float], float, float, float, float, float]:
    """(velocity NED, pressure, temperature, density, TAS, impact pressure) of state x."""
    c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    vn, ve, vd = frames.body_to_ned(c, x[X_U], x[X_V], x[X_W])
    temperature, pressure, density = atmosphere.air(int(e[E_ATMOSPHERE]), x[X_ALT])
    airspeed = math.sqrt(
        (vn - e[E_WIND_N]) ** 2 + (ve - e[E_WIND_E]) ** 2 + (vd - e[E_WIND_D]) ** 2
    )
    impact = atmosphere.impact_pressure_pa(airspeed, temperature, pressure)
    return (vn, ve, vd), pressure, temperature, density, airspeed, impact


# What truth_fields and interval_truth_fields return: Truth's fields after time_s, in
# order (lat, lon still in rad, the ground's altitude NO_GROUND_ALT_M for none).
TruthFields = tuple[
    tuple[float, float, float],
    tuple[float, float, float],
    tuple[float, float, float, float],
    float,
    float,
    float,
    tuple[float, float, float],
    float,
    float,
    float,
    float,
    float,
    tuple[float, float, float],
    float,
]


@kernel
def truth_fields(x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray) -> TruthFields:
    """Truth's fields after time_s, in order, in one call (lat, lon still in rad)."""
    force, velocity, pressure, temperature, density, airspeed, impact = _measurable(x, u, a, e)
    air = (velocity, pressure, temperature, density, airspeed, impact)
    return _fields(x, e, force, (x[X_P], x[X_Q], x[X_R]), air)


@kernel
def _fields(
    x: np.ndarray,
    e: np.ndarray,
    force: tuple[float, float, float],
    rates: tuple[float, float, float],
    air: tuple[tuple[float, float, float], float, float, float, float, float],
) -> TruthFields:
    """TruthFields of state x in environment e with the IMU's ``force`` and ``rates``.

    ``air``: ``_air_data``'s (velocity, pressure, temperature, density, airspeed,
    impact pressure).
    """
    velocity, pressure, temperature, density, airspeed, impact = air
    return (
        force,
        rates,
        (x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3]),
        x[X_LAT],
        x[X_LON],
        x[X_ALT],
        velocity,
        pressure,
        temperature,
        density,
        airspeed,
        impact,
        (e[E_WIND_N], e[E_WIND_E], e[E_WIND_D]),
        e[E_GROUND_ALT],
    )


# Slots of an interval's sums (sitl.sim.simulation.MotionInterval): trapezoidal sums over
# its steps of the body rates [rad/s] and of the kinematic part of the body
# acceleration (U' - f: the rotation terms and gravity [m/s^2]), and the body
# velocity at its start [m/s].
S_P, S_Q, S_R = 0, 1, 2
S_KX, S_KY, S_KZ = 3, 4, 5
S_U0, S_V0, S_W0 = 6, 7, 8
N_SUMS = 9


@kernel
def interval_truth_fields(
    x: np.ndarray, e: np.ndarray, sums: np.ndarray, n: int, dt: float
) -> TruthFields:
    """``truth_fields`` of state x with the IMU's quantities of an interval of n steps.

    The mean body rate is the trapezoidal mean (the S_P.. sums over n); the mean
    specific force the exact change of the body velocity over n * dt [s] less the
    mean of the kinematic terms: U' = f + (V R - W Q + g_x) and likewise
    (sitl.model.rigid_body), so no evaluation of the loads.
    """
    span = n * dt
    force = (
        (x[X_U] - sums[S_U0]) / span - sums[S_KX] / n,
        (x[X_V] - sums[S_V0]) / span - sums[S_KY] / n,
        (x[X_W] - sums[S_W0]) / span - sums[S_KZ] / n,
    )
    rates = (sums[S_P] / n, sums[S_Q] / n, sums[S_R] / n)
    return _fields(x, e, force, rates, _air_data(x, e))


@dataclass(frozen=True, slots=True)
class Truth:
    """The true, measurable state at ``time_s`` [s of simulated time]."""

    time_s: float
    specific_force_body_mps2: tuple[float, float, float]  # accelerometer truth, FRD
    angular_rate_body_radps: tuple[float, float, float]  # gyro truth, FRD
    quaternion: tuple[float, float, float, float]  # body -> NED (w, x, y, z)
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    velocity_ned_mps: tuple[float, float, float]
    static_pressure_pa: float
    temperature_k: float
    air_density_kgpm3: float
    true_airspeed_mps: float
    impact_pressure_pa: float  # pitot - static: what a differential pressure sensor reads
    wind_ned_mps: tuple[float, float, float]
    ground_alt_msl_m: float | None  # elevation of the ground under the aircraft (None: none)

    @classmethod
    def of(
        cls, time_s: float, x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray
    ) -> "Truth":
        """The truth of state x under controls u, aircraft a, environment e."""
        # one compiled call gives every field (a call costs more than its arithmetic)
        return cls.from_fields(time_s, truth_fields(x, u, a, e))

    @classmethod
    def of_interval(
        cls, time_s: float, x: np.ndarray, e: np.ndarray, sums: np.ndarray, n: int, dt_s: float
    ) -> "Truth":
        """The truth of state x with the IMU's quantities the means over an interval.

        ``sums`` (S_* slots) and ``n`` steps of ``dt_s`` [s]: a MotionInterval's
        (sitl.sim.simulation); the rest is of state x in environment e, as ``of``.
        """
        return cls.from_fields(time_s, interval_truth_fields(x, e, sums, n, dt_s))

    @classmethod
    def from_fields(cls, time_s: float, fields: TruthFields) -> "Truth":
        """The truth at ``time_s`` [s] of ``truth_fields``' or ``interval_truth_fields``' tuple."""
        f, w, q, lat, lon, alt, v, p, temp, rho, tas, qc, wind, ground = fields
        make = _make_truth if cls is Truth else cls
        return make(
            time_s,
            f,
            w,
            q,
            _degrees(lat),
            _degrees(lon),
            alt,
            v,
            p,
            temp,
            rho,
            tas,
            qc,
            wind,
            None if ground <= NO_GROUND_ALT_M else ground,
        )


_make_truth = frozen.constructor(Truth)
_degrees = math.degrees
