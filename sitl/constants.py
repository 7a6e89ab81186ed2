"""Physical constants, each with its source. SI units."""

import math

# Standard acceleration of gravity [m/s^2]: ISO 80000-3, also the ISA 1976 value.
STANDARD_GRAVITY_MPS2 = 9.80665

# Gravity the book uses [m/s^2]: Motes, Physics of Flight; C_L0 = 0.5674 balances
# 1111 kg at 44 m/s with this value and rho = 1.225 kg/m^3 (docs/MODEL.md).
BOOK_GRAVITY_MPS2 = 9.81

# Earth radius of the book's spherical navigator [m] (docs/MODEL.md, "R_E").
BOOK_EARTH_RADIUS_M = 6_360_000.0

# WGS-84 defining parameters: NIMA TR8350.2 (3rd ed., 2000), table 3.1.
WGS84_SEMI_MAJOR_AXIS_M = 6_378_137.0
WGS84_FLATTENING = 1.0 / 298.257223563
WGS84_ANGULAR_RATE_RADPS = 7.292115e-5
WGS84_GM_M3PS2 = 3.986004418e14
# Derived: first eccentricity squared and semi-minor axis (TR8350.2 table 3.3).
WGS84_E2 = WGS84_FLATTENING * (2.0 - WGS84_FLATTENING)
WGS84_SEMI_MINOR_AXIS_M = WGS84_SEMI_MAJOR_AXIS_M * (1.0 - WGS84_FLATTENING)
# Somigliana normal gravity (TR8350.2 eq. 4-1, table 3.4): equatorial gravity
# [m/s^2] and the formula constant k [-].
WGS84_GRAVITY_EQUATOR_MPS2 = 9.7803253359
WGS84_SOMIGLIANA_K = 0.00193185265241
# m = omega^2 a^2 b / GM (TR8350.2 table 3.3), used by the height correction eq. 4-3.
WGS84_M = (
    WGS84_ANGULAR_RATE_RADPS**2
    * WGS84_SEMI_MAJOR_AXIS_M**2
    * WGS84_SEMI_MINOR_AXIS_M
    / WGS84_GM_M3PS2
)

# Air, U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), section 1.2.
ISA_SEA_LEVEL_PRESSURE_PA = 101_325.0
ISA_SEA_LEVEL_TEMPERATURE_K = 288.15
ISA_SEA_LEVEL_DENSITY_KGPM3 = 1.225
ISA_GAS_CONSTANT_JPKGK = 8314.32 / 28.9644  # R* / M0 (US76 table 2 and eq. 1)
ISA_EARTH_RADIUS_M = 6_356_766.0  # r0, for geopotential altitude (US76 eq. 18)
# Temperature gradient of the troposphere, 0 to 11 km' [K/m'] (US76 table 4).
ISA_TROPOSPHERE_LAPSE_KPM = -0.0065
AIR_HEAT_CAPACITY_RATIO = 1.4  # gamma of dry air (US76 eq. 50)
# Troposphere temperature lapse rate [K/m'] (per geopotential metre): ISA 1976 / ICAO Doc 7488.
ISA_TROPOSPHERE_LAPSE_KPM = -0.0065

DEG = math.pi / 180.0  # one degree in radians
KNOT_MPS = 1852.0 / 3600.0  # one international knot in m/s
FOOT_M = 0.3048  # one international foot in metres
