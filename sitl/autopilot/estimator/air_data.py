"""Air data: barometric altitude, airspeeds, and the wind and air direction learnt.

Calibrated airspeed from the pitot's differential pressure, true airspeed with the
barometer's pressure and temperature; ISA pressure altitude of the static pressure;
the wind (NE) and the air velocity's direction in the body, learnt while the GPS is
there, give the air velocity that dead reckoning flies on without it.
"""

import math

from sitl import frames
from sitl.autopilot.estimator.geometry import Quaternion, Vector
from sitl.compile.jit import kernel
from sitl.constants import (
    ISA_EARTH_RADIUS_M,
    ISA_GAS_CONSTANT_JPKGK,
    ISA_SEA_LEVEL_PRESSURE_PA,
    ISA_SEA_LEVEL_TEMPERATURE_K,
    ISA_TROPOSPHERE_LAPSE_KPM,
    STANDARD_GRAVITY_MPS2,
)
from sitl.environment import atmosphere
from sitl.limits import clip


@kernel
def pressure_altitude_m(pressure_pa: float) -> float:
    """ISA 1976 geometric pressure altitude [m] of a static pressure [Pa] (troposphere)."""
    exponent = -ISA_GAS_CONSTANT_JPKGK * ISA_TROPOSPHERE_LAPSE_KPM / STANDARD_GRAVITY_MPS2
    geopotential = (
        ISA_SEA_LEVEL_TEMPERATURE_K
        / ISA_TROPOSPHERE_LAPSE_KPM
        * ((pressure_pa / ISA_SEA_LEVEL_PRESSURE_PA) ** exponent - 1.0)
    )
    altitude_m: float = ISA_EARTH_RADIUS_M * geopotential / (ISA_EARTH_RADIUS_M - geopotential)
    return altitude_m


@kernel
def air_velocity(q: Quaternion, direction_body: Vector, tas: float) -> tuple[float, float]:
    """Horizontal air velocity, NED [m/s], of the body -> NED attitude q.

    True airspeed ``tas`` [m/s] along the learnt direction ``direction_body`` (body
    FRD): what the GPS showed the air velocity to be (angle of attack, sideslip and
    the estimate's own heading error together).
    """
    d = frames.body_to_ned(
        frames.quaternion_to_dcm(q[0], q[1], q[2], q[3]),
        direction_body[0],
        direction_body[1],
        direction_body[2],
    )
    return tas * d[0], tas * d[1]


@kernel
def air_data_step(
    q: Quaternion,
    direction_body: Vector,
    tas: float,
    wind_ne: tuple[float, float],
    velocity_ned: Vector,
    wind_gain: float,
    direction_gain: float,
) -> tuple[tuple[float, float], Vector]:
    """(wind NE [m/s], air direction in the body): ``Estimator._learn_air_data``'s step.

    The wind low-passed by ``wind_gain`` toward the ground velocity ``velocity_ned``
    [m/s] less the air velocity (``_air_velocity``), then the direction by
    ``direction_gain`` toward the air velocity in the body over ``tas`` [m/s].
    """
    dcm = frames.quaternion_to_dcm(q[0], q[1], q[2], q[3])
    d = frames.body_to_ned(dcm, direction_body[0], direction_body[1], direction_body[2])
    air_n, air_e = tas * d[0], tas * d[1]
    vn, ve, vd = velocity_ned
    wn, we = wind_ne
    wn, we = wn + wind_gain * (vn - air_n - wn), we + wind_gain * (ve - air_e - we)
    u, v, w = frames.ned_to_body(dcm, vn - wn, ve - we, vd)
    du, dv, dw = direction_body
    k = direction_gain
    return (wn, we), (du + k * (u / tas - du), dv + k * (v / tas - dv), dw + k * (w / tas - dw))


@kernel
def airspeeds(
    differential_pa: float, has_baro: bool, temperature_k: float, pressure_pa: float
) -> tuple[float, float]:
    """(calibrated, true) airspeed [m/s] of a differential pressure [Pa].

    Negative pressures read as zero; the true airspeed in the barometer's air (T [K],
    p [Pa]) when there is one (``has_baro``), else the calibrated.
    """
    impact = clip(differential_pa, 0.0, math.inf)
    cas = atmosphere.calibrated_airspeed_mps(impact)
    if not has_baro:
        return cas, cas
    return cas, atmosphere.true_airspeed_from_calibrated_mps(cas, temperature_k, pressure_pa)
