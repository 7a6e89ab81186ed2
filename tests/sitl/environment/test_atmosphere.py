"""The atmosphere against the U.S. Standard Atmosphere 1976 tables, and airspeeds.

Table values are US76 Table I (geometric altitude, metric units); 0-20 km as the
table prints them, 32 km from the PDAS reprint of the table (889.0 Pa, 1.3555e-2 kg/m^3),
47 km and 71 km computed independently (hydrostatic equation integrated in geometric
altitude with g = g0 (r0 / (r0 + z))^2) and checked against the table's 46/48 km and
70/72 km rows. Note the geometric altitudes: at 11 km geometric the temperature is
216.774 K (the tropopause, 11 km geopotential, is at 11.019 km geometric), and at
20 km geometric the pressure is 5529.3 Pa (5474.9 Pa is 20 km geopotential).
"""

import math

import pytest

from sitl.constants import ISA_GAS_CONSTANT_JPKGK
from sitl.environment import atmosphere

# geometric altitude [m]: temperature [K], pressure [Pa], density [kg/m^3]
US76_TABLE_I = {
    0.0: (288.150, 1.01325e5, 1.22500),
    1000.0: (281.651, 8.98763e4, 1.11166),
    5000.0: (255.676, 5.40482e4, 7.36429e-1),
    11000.0: (216.774, 2.26999e4, 3.64801e-1),
    15000.0: (216.650, 1.21118e4, 1.94755e-1),
    20000.0: (216.650, 5.52929e3, 8.89097e-2),
    32000.0: (228.490, 8.89063e2, 1.35551e-2),
    47000.0: (269.684, 1.15851e2, 1.49652e-3),
    71000.0: (216.846, 4.47956e0, 7.19652e-5),
}

# US76 layer bases, geopotential [m'] -> geometric [m] (r0 H / (r0 - H)) and temperature [K]
LAYER_BASES = [
    (11_000.0, 216.65),
    (20_000.0, 216.65),
    (32_000.0, 228.65),
    (47_000.0, 270.65),
    (51_000.0, 270.65),
    (71_000.0, 214.65),
]


@pytest.mark.parametrize("altitude_m", sorted(US76_TABLE_I))
def test_isa_matches_the_us76_table(altitude_m: float) -> None:
    temperature, pressure, density = atmosphere.isa(altitude_m)
    t_table, p_table, rho_table = US76_TABLE_I[altitude_m]
    assert temperature == pytest.approx(t_table, abs=0.01)
    assert pressure == pytest.approx(p_table, rel=1e-3)
    assert density == pytest.approx(rho_table, rel=1e-3)


@pytest.mark.parametrize(("geopotential_m", "temperature_k"), LAYER_BASES)
def test_layer_bases_sit_at_their_geometric_altitudes(
    geopotential_m: float, temperature_k: float
) -> None:
    r0 = 6_356_766.0  # US76 eq. 18
    geometric = r0 * geopotential_m / (r0 - geopotential_m)
    assert atmosphere.geopotential_altitude_m(geometric) == pytest.approx(geopotential_m, rel=1e-12)
    assert atmosphere.isa(geometric)[0] == pytest.approx(temperature_k, abs=1e-6)


def test_isa_is_continuous_across_the_layer_bases() -> None:
    r0 = 6_356_766.0
    for geopotential_m, _ in LAYER_BASES:
        z = r0 * geopotential_m / (r0 - geopotential_m)
        below, above = atmosphere.isa(z - 1e-3), atmosphere.isa(z + 1e-3)
        for b, a in zip(below, above, strict=True):
            assert a == pytest.approx(b, rel=1e-6)


def test_isa_obeys_the_gas_law_and_falls_monotonically() -> None:
    previous_p = previous_rho = math.inf
    for altitude in range(-1000, 86_001, 500):
        t, p, rho = atmosphere.isa(float(altitude))
        assert rho == pytest.approx(p / (ISA_GAS_CONSTANT_JPKGK * t), rel=1e-14)
        assert p < previous_p
        assert rho < previous_rho
        previous_p, previous_rho = p, rho


def test_sea_level_model_is_constant() -> None:
    for altitude in (-500.0, 0.0, 1000.0, 5000.0, 20_000.0, 80_000.0):
        assert atmosphere.air(atmosphere.ATMOSPHERE_SEA_LEVEL, altitude) == (
            288.15,
            101_325.0,
            1.225,
        )


def test_isa_model_code_selects_isa() -> None:
    for altitude in (0.0, 3000.0, 25_000.0):
        assert atmosphere.air(atmosphere.ATMOSPHERE_ISA, altitude) == atmosphere.isa(altitude)


def test_speed_of_sound_at_sea_level() -> None:
    assert atmosphere.speed_of_sound_mps(288.15) == pytest.approx(340.294, abs=1e-3)  # US76


@pytest.mark.parametrize("tas_mps", [5.0, 44.0, 100.0, 250.0])
def test_calibrated_airspeed_equals_true_airspeed_at_sea_level(tas_mps: float) -> None:
    t, p, _ = atmosphere.isa(0.0)
    cas = atmosphere.calibrated_airspeed_mps(atmosphere.impact_pressure_pa(tas_mps, t, p))
    assert cas == pytest.approx(tas_mps, rel=1e-12)


@pytest.mark.parametrize("altitude_m", [1000.0, 3000.0, 8000.0])
@pytest.mark.parametrize("tas_mps", [44.0, 80.0])
def test_calibrated_airspeed_is_lower_than_true_airspeed_aloft(
    altitude_m: float, tas_mps: float
) -> None:
    t, p, rho = atmosphere.isa(altitude_m)
    cas = atmosphere.calibrated_airspeed_mps(atmosphere.impact_pressure_pa(tas_mps, t, p))
    eas = tas_mps * math.sqrt(rho / 1.225)  # equivalent airspeed
    # compressibility puts CAS a little above EAS aloft (0.02% to 0.55% here)
    assert eas < cas < tas_mps
    assert cas / eas - 1.0 < 0.01


def test_impact_pressure_tends_to_the_dynamic_pressure_at_low_mach() -> None:
    t, p, rho = atmosphere.isa(2000.0)
    tas = 20.0  # Mach 0.06: q_c = q (1 + M^2 / 4 + ...)
    q = 0.5 * rho * tas * tas
    mach = tas / atmosphere.speed_of_sound_mps(t)
    assert atmosphere.impact_pressure_pa(tas, t, p) == pytest.approx(
        q * (1.0 + mach * mach / 4.0), rel=1e-5
    )
