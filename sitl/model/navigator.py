"""The navigator: latitude, longitude and altitude from NED velocities, and gravity.

Two Earth models:
- ``book``: the book's sphere, R_E = 6360 km, with the book's constant g = 9.81 m/s^2.
- ``wgs84``: the WGS-84 ellipsoid (NIMA TR8350.2) with meridian and prime-vertical
  radii of curvature, and Somigliana normal gravity with its height correction.
Altitude is height above the model's surface; for WGS-84 that surface stands in for
mean sea level (geoid separation is not modelled here).
"""

import math

from sitl.compile.jit import kernel
from sitl.constants import (
    BOOK_EARTH_RADIUS_M,
    BOOK_GRAVITY_MPS2,
    WGS84_E2,
    WGS84_FLATTENING,
    WGS84_GRAVITY_EQUATOR_MPS2,
    WGS84_M,
    WGS84_SEMI_MAJOR_AXIS_M,
    WGS84_SOMIGLIANA_K,
)
from sitl.geodesy import radii_of_curvature_m

EARTH_BOOK = 0
EARTH_WGS84 = 1
EARTH_MODELS = {"book": EARTH_BOOK, "wgs84": EARTH_WGS84}

# Keep 1/cos(lat) finite at the poles [rad]: about 1 mm from the pole.
_POLE_GUARD_COS = 1e-10


@kernel
def radii_m(model: int, lat_rad: float) -> tuple[float, float]:
    """Meridian (north-south) and prime-vertical (east-west) radii of curvature [m].

    The book's sphere: R_E both; WGS-84: ``sitl.geodesy.radii_of_curvature_m``.
    """
    if model == EARTH_BOOK:
        return BOOK_EARTH_RADIUS_M, BOOK_EARTH_RADIUS_M
    return radii_of_curvature_m(lat_rad)


@kernel
def position_rates(
    model: int, lat_rad: float, alt_m: float, vn_mps: float, ve_mps: float, vd_mps: float
) -> tuple[float, float, float]:
    """(lat', lon' [rad/s], alt' [m/s]) from the NED velocity over the Earth model.

    For the book's sphere this is its update divided by dt:
    lat' = V_N / (R_E + alt), lon' = V_E / ((R_E + alt) cos lat), alt' = -V_D.
    """
    meridian, prime_vertical = radii_m(model, lat_rad)
    cos_lat = max(math.cos(lat_rad), _POLE_GUARD_COS)
    return (
        vn_mps / (meridian + alt_m),
        ve_mps / ((prime_vertical + alt_m) * cos_lat),
        -vd_mps,
    )


@kernel
def gravity_mps2(model: int, lat_rad: float, alt_m: float) -> float:
    """Magnitude of gravity [m/s^2], acting along NED down.

    Book: the constant 9.81. WGS-84: Somigliana normal gravity on the ellipsoid
    (TR8350.2 eq. 4-1) with the second-order height correction (eq. 4-3).
    """
    if model == EARTH_BOOK:
        return BOOK_GRAVITY_MPS2
    s2 = math.sin(lat_rad) ** 2
    gamma0 = (
        WGS84_GRAVITY_EQUATOR_MPS2
        * (1.0 + WGS84_SOMIGLIANA_K * s2)
        / math.sqrt(1.0 - WGS84_E2 * s2)
    )
    a = WGS84_SEMI_MAJOR_AXIS_M
    f = WGS84_FLATTENING
    height_term = 1.0 - 2.0 / a * (1.0 + f + WGS84_M - 2.0 * f * s2) * alt_m
    return gamma0 * (height_term + 3.0 * alt_m * alt_m / (a * a))


@kernel
def wrap_position(lat_rad: float, lon_rad: float) -> tuple[float, float]:
    """Latitude in [-pi/2, pi/2] and longitude in [-pi, pi) [rad], across the poles too.

    Flying over a pole continues on the far meridian: lat -> pi - lat, lon -> lon + pi.
    """
    half_pi = 0.5 * math.pi
    if lat_rad > half_pi:
        lat_rad = math.pi - lat_rad
        lon_rad += math.pi
    elif lat_rad < -half_pi:
        lat_rad = -math.pi - lat_rad
        lon_rad += math.pi
    return lat_rad, (lon_rad + math.pi) % (2.0 * math.pi) - math.pi
