"""WGS-84 radii and the local north/east frames against known values and each other."""

import math

import pytest

from sitl import geodesy
from sitl.constants import WGS84_E2, WGS84_SEMI_MAJOR_AXIS_M
from sitl.geodesy import (
    LocalFrame,
    metres_per_radian,
    ned_offset_to_geodetic,
    north_east_m,
    offset_geodetic,
    radii_of_curvature_m,
)

A = WGS84_SEMI_MAJOR_AXIS_M
HOME = (35.0844, -106.6504)  # Albuquerque


def test_radii_at_the_equator_and_the_pole():
    # TR8350.2: M = a (1 - e^2), N = a at the equator; M = N = a / sqrt(1 - e^2) at a pole
    assert radii_of_curvature_m(0.0) == pytest.approx((A * (1.0 - WGS84_E2), A), rel=1e-15)
    pole = A / math.sqrt(1.0 - WGS84_E2)
    assert radii_of_curvature_m(math.pi / 2) == pytest.approx((pole, pole), rel=1e-15)


@pytest.mark.parametrize("lat_deg", [-60.0, 0.0, 35.0844, 89.0])
def test_metres_per_radian_are_the_radii_at_height(lat_deg):
    meridian, prime = radii_of_curvature_m(math.radians(lat_deg))
    north, east = metres_per_radian(lat_deg, 1632.0)
    assert north == pytest.approx(meridian + 1632.0, rel=1e-14)
    assert east == pytest.approx((prime + 1632.0) * math.cos(math.radians(lat_deg)), rel=1e-14)


def test_the_estimators_frame_inverts_the_gps_offset():
    lat, lon, alt = ned_offset_to_geodetic(*HOME, 1632.0, 3000.0, -2000.0, -50.0)
    assert alt == 1682.0
    north, east = north_east_m(lat, lon, *HOME, 1632.0)
    assert (north, east) == pytest.approx((3000.0, -2000.0), abs=1e-6)
    # across the antimeridian the short way round, both ways
    lat, lon = offset_geodetic(0.0, 179.9995, *metres_per_radian(0.0, 0.0), 0.0, 111.3)
    assert -180.0 <= lon < -179.999
    assert north_east_m(lat, lon, 0.0, 179.9995, 0.0)[1] == pytest.approx(111.3, abs=1e-6)


def test_the_home_radii_memo_is_bounded():
    for k in range(40):
        north_east_m(35.0, -106.0, 30.0 + 0.1 * k, -106.0, 0.0)
    assert geodesy._home_radii.cache_info().currsize <= 16


def test_local_frame_round_trip_and_scale():
    home = LocalFrame(*HOME, 1632.0)
    lat, lon = home.to_geodetic(3000.0, -2000.0)
    north, east = home.to_ne(lat, lon)
    assert (north, east) == pytest.approx((3000.0, -2000.0), abs=1e-6)
    # a degree of latitude at 35 deg N is 110.95 km on WGS-84
    assert home.to_ne(36.0844, -106.6504)[0] == pytest.approx(110_950.0, rel=1e-3)
    # across the antimeridian the short way round
    date_line = LocalFrame(0.0, 179.9995)
    assert date_line.to_ne(0.0, -179.9995)[1] == pytest.approx(111.3, rel=1e-2)
    # the same ground as the estimator's frame, to well under a millimetre
    assert home.to_ne(lat, lon) == pytest.approx(north_east_m(lat, lon, *HOME, 1632.0), abs=1e-4)
