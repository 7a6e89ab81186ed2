"""The navigator: the book's spherical Earth and the WGS-84 ellipsoid, and gravity.

Book: R_E = 6360 km (docs/MODEL.md), so one degree of latitude is 2 pi (R_E + h) / 360 of
northward travel, about 111 km (the book's behaviour 8). WGS-84 values are from NIMA
TR8350.2 (3rd ed.): a = 6378137 m, e^2 = 6.69437999014e-3; meridian radius a (1 - e^2)
at the equator and a / sqrt(1 - e^2) at the poles; normal gravity 9.7803253359 m/s^2
at the equator and 9.8321849378 m/s^2 at the poles.
"""

import itertools
import math

import pytest

from sitl.constants import BOOK_EARTH_RADIUS_M
from sitl.environment.conditions import Environment
from sitl.model import navigator
from sitl.model.state import State
from sitl.profile.aircraft import load_aircraft
from sitl.sim.simulation import Simulation
from sitl.sim.trim import trim

BOOK = navigator.EARTH_BOOK
WGS84 = navigator.EARTH_WGS84
AIRSPEED_MPS = 44.0  # the book's cruise
ALT_M = 1000.0


def _cruise(heading_deg: float, lat_deg: float, duration_s: float) -> tuple[State, State]:
    """Trimmed book-c172 in the book's world flown straight for duration_s: (start, end)."""
    aircraft = load_aircraft("book-c172")
    environment = Environment.book()
    level = trim(
        aircraft,
        environment,
        airspeed_mps=AIRSPEED_MPS,
        alt_m=ALT_M,
        lat_deg=lat_deg,
        lon_deg=-120.0,
        heading_deg=heading_deg,
    )
    sim = Simulation(aircraft, environment, level.state)
    sim.step(level.controls, n=math.ceil(duration_s / sim.config.dt_s))
    return level.state, sim.state


# --- the book's sphere ---------------------------------------------------------------


def test_book_position_rates_are_the_book_update_per_second() -> None:
    lat = math.radians(35.0)
    vn, ve, vd = 40.0, -12.0, 3.0
    lat_dot, lon_dot, alt_dot = navigator.position_rates(BOOK, lat, ALT_M, vn, ve, vd)
    radius = BOOK_EARTH_RADIUS_M + ALT_M
    assert lat_dot == pytest.approx(vn / radius, rel=1e-15)
    assert lon_dot == pytest.approx(ve / (radius * math.cos(lat)), rel=1e-15)
    assert alt_dot == -vd


def test_book_degree_of_latitude_is_2_pi_r_over_360_of_northward_travel() -> None:
    metres_per_degree = 2.0 * math.pi * (BOOK_EARTH_RADIUS_M + ALT_M) / 360.0  # 111 020 m
    start, end = _cruise(0.0, 10.0, metres_per_degree / AIRSPEED_MPS)
    lat_change_deg = math.degrees(end.lat_rad - start.lat_rad)
    travelled_m = end.north_m - start.north_m
    assert lat_change_deg == pytest.approx(1.0, abs=1e-4)  # it flew one degree north...
    # measured: 3e-10 off. 0.1% would do for the book, but R_E without h would be
    # 1.6e-4 off at 1000 m and must not pass
    assert travelled_m / lat_change_deg == pytest.approx(metres_per_degree, rel=1e-6)
    assert 110_500.0 < travelled_m < 111_500.0  # ...in about 111 km (the book's behaviour 8)
    # straight and level north: no eastward drift, altitude held
    assert abs(end.lon_rad - start.lon_rad) < 1e-12
    assert end.alt_m == pytest.approx(ALT_M, abs=0.01)


def test_book_east_travel_at_60_deg_changes_longitude_twice_as_fast() -> None:
    duration_s = 600.0
    equator = _cruise(90.0, 0.0, duration_s)
    sixty = _cruise(90.0, 60.0, duration_s)
    changes = []
    for start, end in (equator, sixty):
        assert end.east_m - start.east_m == pytest.approx(AIRSPEED_MPS * duration_s, rel=1e-3)
        assert end.lat_rad == pytest.approx(start.lat_rad, abs=1e-12)  # due east, no drift
        changes.append(end.lon_rad - start.lon_rad)
    assert changes[0] > 0.0
    assert changes[1] / changes[0] == pytest.approx(1.0 / math.cos(math.radians(60.0)), rel=1e-9)


def test_book_gravity_is_constant() -> None:
    for lat_deg in (0.0, 45.0, 90.0):
        for alt in (0.0, 3000.0, 20_000.0):
            assert navigator.gravity_mps2(BOOK, math.radians(lat_deg), alt) == 9.81


def test_book_radii_are_the_sphere() -> None:
    for lat_deg in (0.0, 45.0, 89.0):
        assert navigator.radii_m(BOOK, math.radians(lat_deg)) == (6_360_000.0, 6_360_000.0)


def test_longitude_rate_stays_finite_at_the_pole() -> None:
    for model in (BOOK, WGS84):
        rates = navigator.position_rates(model, math.pi / 2, ALT_M, 0.0, 10.0, 0.0)
        assert all(math.isfinite(r) for r in rates)


# --- WGS-84 -------------------------------------------------------------------------------


def test_wgs84_radii_of_curvature_at_the_equator_and_the_pole() -> None:
    meridian, prime_vertical = navigator.radii_m(WGS84, 0.0)
    assert meridian == pytest.approx(6_335_439.327, abs=1e-3)  # a (1 - e^2)
    assert prime_vertical == pytest.approx(6_378_137.0, abs=1e-6)  # a
    meridian, prime_vertical = navigator.radii_m(WGS84, math.pi / 2)
    assert meridian == pytest.approx(6_399_593.626, abs=1e-3)  # a / sqrt(1 - e^2)
    assert prime_vertical == pytest.approx(6_399_593.626, abs=1e-3)  # the pole is round


@pytest.mark.parametrize(("lat_deg", "metres"), [(0.0, 110_574.0), (90.0, 111_694.0)])
def test_wgs84_degree_of_latitude(lat_deg: float, metres: float) -> None:
    """Northward speed over latitude rate: the length of a degree of latitude there."""
    speed = 100.0
    lat_dot, _, _ = navigator.position_rates(WGS84, math.radians(lat_deg), 0.0, speed, 0.0, 0.0)
    assert speed / lat_dot * math.pi / 180.0 == pytest.approx(metres, abs=1.0)


def test_wgs84_degree_of_latitude_grows_toward_the_pole() -> None:
    lengths = [
        math.radians(1.0) * navigator.radii_m(WGS84, math.radians(lat))[0] for lat in range(91)
    ]
    assert all(b > a for a, b in itertools.pairwise(lengths))
    assert lengths[45] == pytest.approx(111_132.0, abs=1.0)


@pytest.mark.parametrize(("lat_deg", "gravity"), [(0.0, 9.7803253359), (90.0, 9.8321849378)])
def test_somigliana_gravity_at_the_equator_and_the_pole(lat_deg: float, gravity: float) -> None:
    assert navigator.gravity_mps2(WGS84, math.radians(lat_deg), 0.0) == pytest.approx(
        gravity, abs=1e-9
    )


def test_somigliana_gravity_rises_toward_the_poles() -> None:
    values = [navigator.gravity_mps2(WGS84, math.radians(lat), 0.0) for lat in range(91)]
    assert all(b > a for a, b in itertools.pairwise(values))
    assert navigator.gravity_mps2(WGS84, math.radians(-30.0), 0.0) == pytest.approx(
        values[30], rel=1e-15
    )


@pytest.mark.parametrize("lat_deg", [0.0, 30.0, 45.0, 60.0, 90.0])
def test_gravity_falls_about_3_086e_6_per_metre_of_height(lat_deg: float) -> None:
    lat = math.radians(lat_deg)
    # central difference at the surface: the free-air gradient (3.087e-6 at the equator,
    # 3.083e-6 at the poles; the textbook 0.3086 mGal/m is the mid-latitude value)
    gradient = navigator.gravity_mps2(WGS84, lat, -10.0) - navigator.gravity_mps2(WGS84, lat, 10.0)
    gradient /= 20.0
    assert gradient == pytest.approx(3.086e-6, rel=1e-3)  # measured: within 0.085%
    # over the height band of light aircraft it stays linear to 0.1%
    drop = navigator.gravity_mps2(WGS84, lat, 0.0) - navigator.gravity_mps2(WGS84, lat, 3000.0)
    assert drop / 3000.0 == pytest.approx(gradient, rel=1e-3)


def test_flying_over_the_pole_continues_on_the_far_meridian():
    from sitl.model.navigator import wrap_position

    lat, lon = wrap_position(math.radians(90.5), math.radians(10.0))
    assert math.degrees(lat) == pytest.approx(89.5)
    assert math.degrees(lon) == pytest.approx(-170.0)
    lat, lon = wrap_position(math.radians(-90.25), math.radians(-100.0))
    assert math.degrees(lat) == pytest.approx(-89.75)
    assert math.degrees(lon) == pytest.approx(80.0)
    assert wrap_position(0.5, math.radians(181.0))[1] == pytest.approx(math.radians(-179.0))
