"""Geodesy on the WGS-84 ellipsoid: radii of curvature and local north/east frames.

The meridian radius M = a (1 - e^2) / (1 - e^2 sin^2 lat)^1.5 and the prime-vertical
radius N = a / sqrt(1 - e^2 sin^2 lat) (NIMA TR8350.2 section 4) turn small angles
of latitude and longitude into metres north and east: d_north = (M + h) d_lat and
d_east = (N + h) cos lat d_lon, h the height above the ellipsoid [m].

Written once here, in the three forms the simulator's flights use (each form rounds
its last bit its own way, and the flights' bits are kept):

- ``radii_of_curvature_m`` (M, N): the navigator's integration, the mission frame
  ``LocalFrame`` and the estimator's ``north_east_m``;
- ``metres_per_radian`` (M + h, (N + h) cos lat, with M and N from the cube of
  sqrt(1 - e^2 sin^2 lat)): the GPS's offsets ``ned_offset_to_geodetic`` and
  ``offset_geodetic``, which the estimator also uses for its output position;
- the local frames: ``LocalFrame`` (metres per degree at the home's height, for
  missions and guidance) and ``north_east_m`` (radians times the radii at a given
  height, for the estimator).

Angles in degrees where the name says ``_deg``, else radians; heights in metres.
Imports only ``sitl.constants`` and ``sitl.compile``.
"""

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

from sitl.compile.jit import kernel
from sitl.constants import WGS84_E2, WGS84_SEMI_MAJOR_AXIS_M

# cos(lat) floor of ``metres_per_radian``: keeps the east offset finite within 1 mm of
# the poles.
_MIN_COS_LAT = 1e-10


@kernel
def radii_of_curvature_m(lat_rad: float) -> tuple[float, float]:
    """Meridian (north-south) and prime-vertical (east-west) radii of curvature [m]."""
    s = math.sin(lat_rad)
    w2 = 1.0 - WGS84_E2 * s * s
    prime_vertical = WGS84_SEMI_MAJOR_AXIS_M / math.sqrt(w2)
    meridian = WGS84_SEMI_MAJOR_AXIS_M * (1.0 - WGS84_E2) / (w2 * math.sqrt(w2))
    return meridian, prime_vertical


def metres_per_radian(lat_deg: float, alt_m: float) -> tuple[float, float]:
    """(M + h, (N + h) cos lat) [m/rad] at (lat [deg], h [m]): metres per radian N and E.

    M and N from w = sqrt(1 - e^2 sin^2 lat) as a (1 - e^2) / w^3 and a / w (the same
    radii as ``radii_of_curvature_m``, rounded differently in the last bit); cos lat
    floored at 1e-10 near the poles.
    """
    lat = math.radians(lat_deg)
    s2 = math.sin(lat) ** 2
    w = math.sqrt(1.0 - WGS84_E2 * s2)
    meridian = WGS84_SEMI_MAJOR_AXIS_M * (1.0 - WGS84_E2) / (w * w * w)
    prime = WGS84_SEMI_MAJOR_AXIS_M / w
    cos_lat = max(math.cos(lat), _MIN_COS_LAT)
    return meridian + alt_m, (prime + alt_m) * cos_lat


def offset_geodetic(
    lat_deg: float,
    lon_deg: float,
    north_m_per_rad: float,
    east_m_per_rad: float,
    north_m: float,
    east_m: float,
) -> tuple[float, float]:
    """(lat, lon) [deg] moved north_m, east_m [m], with ``metres_per_radian`` there.

    The longitude wrapped into [-180, 180). (A caller that moves from one place again
    and again keeps its metres per radian.)
    """
    new_lat = lat_deg + math.degrees(north_m / north_m_per_rad)
    new_lon = lon_deg + math.degrees(east_m / east_m_per_rad)
    if not -180.0 <= new_lon < 180.0:
        new_lon = (new_lon + 180.0) % 360.0 - 180.0
    return new_lat, new_lon


def ned_offset_to_geodetic(
    lat_deg: float, lon_deg: float, alt_m: float, north_m: float, east_m: float, down_m: float
) -> tuple[float, float, float]:
    """(lat [deg], lon [deg], alt [m]) moved by a small NED offset [m] (``offset_geodetic``)."""
    north_m_per_rad, east_m_per_rad = metres_per_radian(lat_deg, alt_m)
    new_lat, new_lon = offset_geodetic(
        lat_deg, lon_deg, north_m_per_rad, east_m_per_rad, north_m, east_m
    )
    return new_lat, new_lon, alt_m - down_m


@lru_cache(maxsize=16)
def _home_radii(home_lat_deg: float) -> tuple[float, float, float]:
    """(M, N [m], cos lat) of a home latitude [deg] for ``north_east_m``.

    Memoised (a flight asks for its one home at every step): at most 16 homes kept,
    the least recently used one dropped first.
    """
    meridian, prime = radii_of_curvature_m(math.radians(home_lat_deg))
    return meridian, prime, math.cos(math.radians(home_lat_deg))


def north_east_m(
    lat_deg: float, lon_deg: float, home_lat_deg: float, home_lon_deg: float, alt_m: float
) -> tuple[float, float]:
    """North, east [m] of (lat, lon) [deg] from a home (lat, lon) [deg], at height alt_m [m].

    Flat earth around the home: radians of latitude and longitude (the longitude
    difference wrapped into [-180, 180) deg) times M + h and (N + h) cos lat at the
    home (``radii_of_curvature_m``). Approximately the inverse of ``offset_geodetic``.
    """
    meridian, prime, cos_lat0 = _home_radii(home_lat_deg)
    dlon = (lon_deg - home_lon_deg + 180.0) % 360.0 - 180.0
    north = math.radians(lat_deg - home_lat_deg) * (meridian + alt_m)
    east = math.radians(dlon) * (prime + alt_m) * cos_lat0
    return north, east


@dataclass(frozen=True)
class LocalFrame:
    """North/east [m] around a home (lat, lon [deg], alt MSL [m]): flat earth, WGS-84 radii.

    Metres per degree north and east at the home's height (``radii_of_curvature_m``);
    the frame of missions, guidance and telemetry.
    """

    lat_deg: float
    lon_deg: float
    alt_msl_m: float = 0.0

    @cached_property
    def _scales(self) -> tuple[float, float]:
        """Metres per degree (north, east): once per frame, the frame being frozen."""
        meridian, prime = radii_of_curvature_m(math.radians(self.lat_deg))
        north = math.radians(1.0) * (meridian + self.alt_msl_m)
        east = math.radians(1.0) * (prime + self.alt_msl_m) * math.cos(math.radians(self.lat_deg))
        return north, east

    def to_ne(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """North, east [m] of a point (lat, lon [deg]) from the home."""
        per_deg_n, per_deg_e = self._scales
        dlon = (lon_deg - self.lon_deg + 180.0) % 360.0 - 180.0
        return (lat_deg - self.lat_deg) * per_deg_n, dlon * per_deg_e

    def to_geodetic(self, north_m: float, east_m: float) -> tuple[float, float]:
        """Lat, lon [deg] of a point north/east [m] of the home."""
        per_deg_n, per_deg_e = self._scales
        return self.lat_deg + north_m / per_deg_n, self.lon_deg + east_m / per_deg_e
