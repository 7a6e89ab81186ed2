"""The atmosphere: ISA 1976 and the book's constant sea-level air.

ISA is the U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562) up to 86 km geometric
altitude: seven layers of constant temperature gradient in geopotential altitude.
The book (Motes) flies in constant sea-level air (rho = 1.225 kg/m^3).
"""

import math

from sitl.compile.jit import kernel
from sitl.constants import (
    AIR_HEAT_CAPACITY_RATIO,
    ISA_EARTH_RADIUS_M,
    ISA_GAS_CONSTANT_JPKGK,
    ISA_SEA_LEVEL_DENSITY_KGPM3,
    ISA_SEA_LEVEL_PRESSURE_PA,
    ISA_SEA_LEVEL_TEMPERATURE_K,
    ISA_TROPOSPHERE_LAPSE_KPM,
    STANDARD_GRAVITY_MPS2,
)

ATMOSPHERE_ISA = 0  # ISA 1976 against altitude
ATMOSPHERE_SEA_LEVEL = 1  # the book's constant sea-level air
ATMOSPHERE_MODELS = {"isa": ATMOSPHERE_ISA, "sea-level": ATMOSPHERE_SEA_LEVEL}

# US76 table 4: layer base geopotential altitude [m'] and temperature gradient [K/m'].
# (Tuples, not arrays: numba embeds them as constants and can cache the code.)
_LAYER_BASE_M = (0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0)
_LAYER_LAPSE_KPM = (ISA_TROPOSPHERE_LAPSE_KPM, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002)
_N_LAYERS = len(_LAYER_BASE_M)
_TOP_GEOPOTENTIAL_M = 84_852.0  # 86 km geometric: the end of the seven layers


def _layer_bases() -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Base temperature [K] and pressure [Pa] of every layer, integrated from sea level."""
    temps = [ISA_SEA_LEVEL_TEMPERATURE_K] * _N_LAYERS
    pressures = [ISA_SEA_LEVEL_PRESSURE_PA] * _N_LAYERS
    g_over_r = STANDARD_GRAVITY_MPS2 / ISA_GAS_CONSTANT_JPKGK
    for i in range(1, _N_LAYERS):
        dh = _LAYER_BASE_M[i] - _LAYER_BASE_M[i - 1]
        lapse = _LAYER_LAPSE_KPM[i - 1]
        temps[i] = temps[i - 1] + lapse * dh
        if lapse == 0.0:
            pressures[i] = pressures[i - 1] * math.exp(-g_over_r * dh / temps[i - 1])
        else:
            pressures[i] = pressures[i - 1] * (temps[i] / temps[i - 1]) ** (-g_over_r / lapse)
    return tuple(temps), tuple(pressures)


_LAYER_TEMPERATURE_K, _LAYER_PRESSURE_PA = _layer_bases()


@kernel
def geopotential_altitude_m(altitude_m: float) -> float:
    """Geopotential altitude [m'] of a geometric altitude [m] (US76 eq. 18)."""
    return ISA_EARTH_RADIUS_M * altitude_m / (ISA_EARTH_RADIUS_M + altitude_m)


@kernel
def isa(altitude_m: float) -> tuple[float, float, float]:
    """ISA 1976 at a geometric altitude above mean sea level.

    Returns (temperature [K], static pressure [Pa], density [kg/m^3]). Below sea
    level the first layer is extended (as US76 does down to -5 km); above 86 km the
    last layer's gradient is held, a choice of ours that keeps values finite.
    """
    h = geopotential_altitude_m(altitude_m)
    h = min(h, _TOP_GEOPOTENTIAL_M)
    i = 0
    while i < _N_LAYERS - 1 and h >= _LAYER_BASE_M[i + 1]:
        i += 1
    dh = h - _LAYER_BASE_M[i]
    lapse = _LAYER_LAPSE_KPM[i]
    t_base = _LAYER_TEMPERATURE_K[i]
    g_over_r = STANDARD_GRAVITY_MPS2 / ISA_GAS_CONSTANT_JPKGK
    if lapse == 0.0:
        temperature = t_base
        pressure = _LAYER_PRESSURE_PA[i] * math.exp(-g_over_r * dh / t_base)
    else:
        temperature = t_base + lapse * dh
        pressure = _LAYER_PRESSURE_PA[i] * (temperature / t_base) ** (-g_over_r / lapse)
    density = pressure / (ISA_GAS_CONSTANT_JPKGK * temperature)
    return temperature, pressure, density


@kernel
def air(model: int, altitude_m: float) -> tuple[float, float, float]:
    """Temperature [K], pressure [Pa] and density [kg/m^3] of the chosen atmosphere model."""
    if model == ATMOSPHERE_SEA_LEVEL:
        return (
            ISA_SEA_LEVEL_TEMPERATURE_K,
            ISA_SEA_LEVEL_PRESSURE_PA,
            ISA_SEA_LEVEL_DENSITY_KGPM3,
        )
    return isa(altitude_m)


@kernel
def speed_of_sound_mps(temperature_k: float) -> float:
    """Speed of sound [m/s] in dry air at a temperature [K] (US76 eq. 50)."""
    return math.sqrt(AIR_HEAT_CAPACITY_RATIO * ISA_GAS_CONSTANT_JPKGK * temperature_k)


@kernel
def impact_pressure_pa(true_airspeed_mps: float, temperature_k: float, pressure_pa: float) -> float:
    """Impact pressure q_c [Pa] (pitot minus static), subsonic isentropic flow."""
    gamma = AIR_HEAT_CAPACITY_RATIO
    mach = true_airspeed_mps / speed_of_sound_mps(temperature_k)
    q_c: float = pressure_pa * (
        (1.0 + 0.5 * (gamma - 1.0) * mach * mach) ** (gamma / (gamma - 1.0)) - 1.0
    )
    return q_c


@kernel
def calibrated_airspeed_mps(impact_pa: float) -> float:
    """Calibrated airspeed [m/s] from impact pressure [Pa] (sea-level ISA reference)."""
    gamma = AIR_HEAT_CAPACITY_RATIO
    p0 = ISA_SEA_LEVEL_PRESSURE_PA
    a0 = speed_of_sound_mps(ISA_SEA_LEVEL_TEMPERATURE_K)
    ratio = (impact_pa / p0 + 1.0) ** ((gamma - 1.0) / gamma) - 1.0
    return a0 * math.sqrt(2.0 / (gamma - 1.0) * max(ratio, 0.0))


@kernel
def true_airspeed_from_calibrated_mps(
    calibrated_mps: float, temperature_k: float, pressure_pa: float
) -> float:
    """True airspeed [m/s] of a calibrated airspeed [m/s] in air at (T [K], p [Pa])."""
    gamma = AIR_HEAT_CAPACITY_RATIO
    p0 = ISA_SEA_LEVEL_PRESSURE_PA
    a0 = speed_of_sound_mps(ISA_SEA_LEVEL_TEMPERATURE_K)
    ratio = 1.0 + 0.5 * (gamma - 1.0) * (calibrated_mps / a0) ** 2
    impact = p0 * (ratio ** (gamma / (gamma - 1.0)) - 1.0)
    mach2 = 2.0 / (gamma - 1.0) * ((impact / pressure_pa + 1.0) ** ((gamma - 1.0) / gamma) - 1.0)
    return math.sqrt(mach2) * speed_of_sound_mps(temperature_k)
