"""WMM2025 main field against NOAA's official test values and physical behaviour."""

import hashlib
import json
import math
import os
import subprocess
import sys
import warnings
from datetime import UTC, date, datetime, timedelta, timezone
from importlib import resources

import numpy as np
import pytest

from sitl.environment.magnetic import (
    WMM2025,
    OutsideValidityWarning,
    decimal_year,
    declination_deg,
    field_ned_gauss,
    field_ned_nt,
    inclination_deg,
    parse_cof,
    total_intensity_nt,
)

# The WMM2025 technical report's test-value table (NOAA NCEI, CIRES-Geomagnetism/wmm,
# tests/WMM2025_TEST_VALUE_TABLE_FOR_REPORT.txt, commit ed8bc33): the values verbatim,
# re-spaced into two tables to fit the line length, the grid-variation column left out.
# Columns: date [decimal yr], height above WGS-84 [km], geodetic lat, lon [deg], then
# X, Y, Z, H, F [nT], I, D [deg]; and the rates Xdot, Ydot, Zdot, Hdot, Fdot [nT/yr],
# Idot, Ddot [deg/yr].
REPORT_FIELD = """
2025.0    0.0   80.0    0.0    6521.6     145.9   54791.5    6523.2   55178.5   83.21   1.28
2025.0    0.0    0.0  120.0   39677.8    -109.6  -10580.2   39677.9   41064.3  -14.93  -0.16
2025.0    0.0  -80.0  240.0    6117.5   15751.9  -52022.5   16898.1   54698.2  -72.00  68.78
2025.0  100.0   80.0    0.0    6216.0      92.4   52598.8    6216.7   52964.9   83.26   0.85
2025.0  100.0    0.0  120.0   37688.6     -96.2  -10152.1   37688.7   39032.1  -15.08  -0.15
2025.0  100.0  -80.0  240.0    5907.6   14780.3  -49540.7   15917.1   52035.0  -72.19  68.21
2027.5    0.0   80.0    0.0    6500.8     294.5   54869.4    6507.5   55253.9   83.24   2.59
2027.5    0.0    0.0  120.0   39701.6    -167.4  -10381.8   39702.0   41036.9  -14.65  -0.24
2027.5    0.0  -80.0  240.0    6200.7   15730.3  -51783.7   16908.3   54474.2  -71.92  68.49
2027.5  100.0   80.0    0.0    6196.7     233.8   52670.5    6201.1   53034.3   83.29   2.16
2027.5  100.0    0.0  120.0   37711.5    -148.7   -9969.8   37711.8   39007.4  -14.81  -0.23
2027.5  100.0  -80.0  240.0    5984.0   14760.1  -49317.7   15927.0   51825.7  -72.10  67.93
"""
REPORT_RATES = """
2025.0    0.0   80.0    0.0    -8.3    59.5    31.1    -7.0    30.1   0.01   0.52
2025.0    0.0    0.0  120.0     9.5   -23.1    79.4     9.6   -11.2   0.11  -0.03
2025.0    0.0  -80.0  240.0    33.3    -8.6    95.5     4.0   -89.6   0.03  -0.12
2025.0  100.0   80.0    0.0    -7.7    56.5    28.7    -6.9    27.6   0.01   0.52
2025.0  100.0    0.0  120.0     9.2   -21.0    72.9     9.2   -10.0   0.11  -0.03
2025.0  100.0  -80.0  240.0    30.6    -8.0    89.2     3.9   -83.8   0.03  -0.11
2027.5    0.0   80.0    0.0    -8.3    59.5    31.1    -5.6    30.3   0.01   0.53
2027.5    0.0    0.0  120.0     9.5   -23.1    79.4     9.6   -10.7   0.11  -0.03
2027.5    0.0  -80.0  240.0    33.3    -8.6    95.5     4.2   -89.5   0.04  -0.12
2027.5  100.0   80.0    0.0    -7.7    56.5    28.7    -5.6    27.8   0.01   0.52
2027.5  100.0    0.0  120.0     9.2   -21.0    72.9     9.3    -9.7   0.11  -0.03
2027.5  100.0  -80.0  240.0    30.6    -8.0    89.2     4.0   -83.7   0.03  -0.11
"""


def table(text: str) -> list[tuple[float, ...]]:
    return [tuple(float(v) for v in line.split()) for line in text.strip().splitlines()]


# Every fifth row of NOAA's 100-point WMM2025 test values in high precision
# (CIRES-Geomagnetism/wmm, tests/WMM2025_FINAL_TEST_VALUES_HIGHPREC.txt, commit ed8bc33):
# (date [yr], height [km], lat, lon [deg], X, Y, Z [nT], D, I [deg]).
HIGH_PRECISION_ROWS = [
    (2025, 28, 89, -121, -255.388723, -1482.460628, 56194.288771, -99.77, 88.47),
    (2025, 39, -59, -8, 14358.095523, -4049.107540, -24389.086374, -15.75, -58.55),
    (2025.5, 6, -36, -137, 23781.930678, 8786.698927, -32577.518648, 20.28, -52.11),
    (2025.5, 8, -66, 17, 15201.438652, -9925.501123, -30881.123197, -33.14, -59.55),
    (2026, 74, -57, 3, 13268.119649, -5498.179626, -23576.062921, -22.51, -58.65),
    (2026, 62, -14, 99, 33437.828630, -835.919473, -33100.922253, -1.43, -44.70),
    (2026.5, 14, 0, 80, 39431.415992, -2133.456168, -12188.838466, -3.10, -17.15),
    (2026.5, 12, 33, -145, 24136.839639, 5112.225422, 32162.934508, 11.96, 52.51),
    (2027, 37, -66, -5, 16390.771268, -5079.626554, -28608.243575, -17.22, -59.04),
    (2027, 44, -43, -111, 20471.522067, 9245.505620, -29347.556906, 24.31, -52.57),
    (2027.5, 8, 62, 53, 12260.425578, 4315.497527, 54849.810218, 19.39, 76.67),
    (2027.5, 73, -72, 95, -2912.418045, -12984.118939, -55399.217725, -102.64, -76.49),
    (2028, 49, 20, 167, 30131.436134, 2689.876669, 15295.611788, 5.10, 26.82),
    (2028, 75, 79, 125, 2447.595900, -823.235047, 57308.751756, -18.59, 87.42),
    (2028.5, 28, 54, -120, 14735.145798, 4066.959949, 52393.678137, 15.43, 73.74),
    (2028.5, 72, -62, 65, 6567.891205, -16150.440331, -44267.327811, -67.87, -68.50),
    (2029, 95, -60, -59, 17893.018948, 2700.105868, -26011.845842, 8.58, -55.17),
    (2029, 38, -76, 49, 7991.121323, -16588.167977, -44151.303941, -64.28, -67.36),
    (2029.5, 31, 13, -132, 27795.620707, 4421.061344, 17187.983590, 9.04, 31.41),
    (2029.5, 66, -21, 32, 15578.335534, -4066.430831, -24494.877642, -14.63, -56.68),
]

# Half a unit in the last printed digit, plus float slack: "rounds to the table's value".
HALF_TENTH_NT = 0.05 + 1e-4
HALF_HUNDREDTH_DEG = 0.005 + 1e-4

WMM2025_COF_SHA256 = "06791cd95faba7bdf4a709808f2715a53fe689b29c23b9886bc2196fa9b3eb13"


def elements(lat_deg: float, lon_deg: float, alt_m: float, year: float) -> dict[str, float]:
    """X, Y, Z, H, F [nT], I, D [deg] and their yearly rates, as the WMM defines them."""
    x, y, z = field_ned_nt(lat_deg, lon_deg, alt_m, year)
    # The field is linear in the coefficients, so a one-year difference is the exact rate.
    x1, y1, z1 = field_ned_nt(lat_deg, lon_deg, alt_m, year + 1.0)
    xd, yd, zd = x1 - x, y1 - y, z1 - z
    h = math.hypot(x, y)
    f = math.hypot(h, z)
    hd = (x * xd + y * yd) / h
    return {
        "X": x,
        "Y": y,
        "Z": z,
        "H": h,
        "F": f,
        "I": math.degrees(math.atan2(z, h)),
        "D": math.degrees(math.atan2(y, x)),
        "Xdot": xd,
        "Ydot": yd,
        "Zdot": zd,
        "Hdot": hd,
        "Fdot": (x * xd + y * yd + z * zd) / f,
        "Idot": math.degrees((h * zd - z * hd) / (f * f)),
        "Ddot": math.degrees((x * yd - y * xd) / (h * h)),
    }


# --- NOAA's official test values ---------------------------------------------------


def point_id(row: tuple[float, ...]) -> str:
    return f"{row[0]}-{row[1]:g}km-{row[2]:g}-{row[3]:g}"


@pytest.mark.parametrize("row", table(REPORT_FIELD), ids=point_id)
def test_report_table_field_and_angles(row):
    year, height_km, lat, lon, x, y, z, h, f, inc, dec = row
    got = elements(lat, lon, height_km * 1000.0, year)
    for name, expected in (("X", x), ("Y", y), ("Z", z), ("H", h), ("F", f)):
        assert abs(got[name] - expected) <= HALF_TENTH_NT, (name, got[name], expected)
    for name, expected in (("I", inc), ("D", dec)):
        assert abs(got[name] - expected) <= HALF_HUNDREDTH_DEG, (name, got[name], expected)


@pytest.mark.parametrize("row", table(REPORT_RATES), ids=point_id)
def test_report_table_secular_variation(row):
    year, height_km, lat, lon, xd, yd, zd, hd, fd, incd, decd = row
    got = elements(lat, lon, height_km * 1000.0, year)
    for name, expected in (("Xdot", xd), ("Ydot", yd), ("Zdot", zd), ("Hdot", hd), ("Fdot", fd)):
        assert abs(got[name] - expected) <= HALF_TENTH_NT, (name, got[name], expected)
    for name, expected in (("Idot", incd), ("Ddot", decd)):
        assert abs(got[name] - expected) <= HALF_HUNDREDTH_DEG, (name, got[name], expected)


@pytest.mark.parametrize("row", HIGH_PRECISION_ROWS, ids=lambda r: f"{r[0]}-{r[2]}-{r[3]}")
def test_high_precision_test_values(row):
    year, height_km, lat, lon, x, y, z, dec, inc = row
    got = field_ned_nt(lat, lon, height_km * 1000.0, year)
    # Measured worst case over all 100 rows: 7e-4 nT (the file is from NOAA's C code).
    np.testing.assert_allclose(got, (x, y, z), rtol=0.0, atol=2e-3)
    assert abs(declination_deg(lat, lon, height_km * 1000.0, year) - dec) <= HALF_HUNDREDTH_DEG
    assert abs(inclination_deg(lat, lon, height_km * 1000.0, year) - inc) <= HALF_HUNDREDTH_DEG


# Declinations from NOAA's own implementation, wmm-calculator 1.4.4 (pip), evaluated
# at 2026.0: Albuquerque 7.8749, Sydney 12.8100, London 1.0768 deg east; with the rate
# dD/dt it gives there (-0.0777, +0.0215, +0.1707 deg/yr).
@pytest.mark.parametrize(
    ("lat", "lon", "alt_m", "dec", "rate"),
    [
        (35.0844, -106.6504, 1600.0, 7.8749, -0.0777),  # Albuquerque, NM
        (-33.8688, 151.2093, 0.0, 12.8100, 0.0215),  # Sydney
        (51.5074, -0.1278, 0.0, 1.0768, 0.1707),  # London
    ],
)
def test_declination_of_distant_places(lat, lon, alt_m, dec, rate):
    assert declination_deg(lat, lon, alt_m, 2026.0) == pytest.approx(dec, abs=1e-4)
    change = declination_deg(lat, lon, alt_m, 2026.5) - declination_deg(lat, lon, alt_m, 2025.5)
    assert change == pytest.approx(rate, abs=1e-3)


def test_albuquerque_field_vector_and_gauss():
    # wmm-calculator 1.4.4 at 2026.0, 1.6 km: X, Y, Z = 22605.737, 3126.716, 42548.424 nT.
    north, east, down = field_ned_gauss(35.0844, -106.6504, 1600.0, 2026.0)
    np.testing.assert_allclose(
        (north, east, down), (0.22605737, 0.03126716, 0.42548424), rtol=0, atol=1e-8
    )
    assert total_intensity_nt(35.0844, -106.6504, 1600.0, 2026.0) == pytest.approx(
        48282.130, abs=1e-3
    )


# --- the coefficient file ---------------------------------------------------------


def test_coefficients_are_the_published_file():
    data = resources.files("sitl.environment").joinpath("data", "WMM2025.COF").read_bytes()
    assert hashlib.sha256(data).hexdigest() == WMM2025_COF_SHA256
    assert WMM2025.name == "WMM-2025"
    assert (WMM2025.epoch_year, WMM2025.valid_to_year, WMM2025.degree) == (2025.0, 2030.0, 12)
    # First and last lines of the file: 1 0 -29351.8 0.0 12.0 0.0; 12 12 -0.7 0.2 -0.1 -0.1.
    assert (WMM2025.g_nt[1, 0], WMM2025.g_rate_ntpyr[1, 0]) == (-29351.8, 12.0)
    assert (WMM2025.g_nt[1, 1], WMM2025.h_nt[1, 1]) == (-1410.8, 4545.4)
    assert (WMM2025.g_nt[12, 12], WMM2025.h_nt[12, 12]) == (-0.7, 0.2)
    assert (WMM2025.g_rate_ntpyr[12, 12], WMM2025.h_rate_ntpyr[12, 12]) == (-0.1, -0.1)
    assert not WMM2025.g_nt.flags.writeable


def test_corrupt_coefficient_files_are_refused():
    header = "    2025.0            WMM-2025        11/13/2024\n"
    with pytest.raises(ValueError, match="corrupt"):
        parse_cof(header + "  1  0  -29351.8       0.0       12.0\n")
    with pytest.raises(ValueError, match="no coefficients"):
        parse_cof(header + "9" * 48 + "\n")
    with pytest.raises(ValueError, match="coefficients"):
        parse_cof(header + "  1  0  -29351.8       0.0       12.0        0.0\n  2  2 1 1 1 1\n")


# --- physical behaviour -----------------------------------------------------------


def surface_grid(year: float, step_deg: float = 2.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lats = np.arange(-90.0, 90.0 + step_deg / 2, step_deg)
    lons = np.arange(-180.0, 180.0, step_deg)
    f = np.array([[total_intensity_nt(la, lo, 0.0, year) for lo in lons] for la in lats])
    return lats, lons, f


def test_intensity_in_physical_range_with_anomaly_and_pole_where_known():
    lats, lons, f = surface_grid(2026.0)
    assert f.min() > 22_000.0 and f.max() < 67_000.0  # measured 22061 and 66950 nT
    i, j = np.unravel_index(np.argmin(f), f.shape)
    assert -40.0 <= lats[i] <= -10.0 and -80.0 <= lons[j] <= 0.0  # South Atlantic Anomaly
    i, j = np.unravel_index(np.argmax(f), f.shape)
    assert lats[i] <= -60.0  # strongest off Antarctica, south of Australia
    # The anomaly keeps weakening (~30 nT/yr); still within a few percent by 2030.
    _, _, f2030 = surface_grid(2030.0, step_deg=5.0)
    assert f2030.min() > 21_500.0 and f2030.max() < 67_500.0


def test_field_falls_off_with_height_like_a_dipole():
    radius_m = 6_371_200.0
    exponents = []
    for lat in range(-85, 90, 10):
        for lon in range(-180, 180, 15):
            f0 = total_intensity_nt(lat, lon, 0.0, 2026.0)
            f100 = total_intensity_nt(lat, lon, 100_000.0, 2026.0)
            dipole = (radius_m / (radius_m + 100_000.0)) ** 3
            assert f100 / f0 == pytest.approx(dipole, rel=0.03)  # measured 0.989-1.025
            exponents.append(math.log(f0 / f100) / math.log(1.0 + 100_000.0 / radius_m))
    assert np.mean(exponents) == pytest.approx(3.0, abs=0.05)  # measured 2.995


def test_declination_changes_smoothly_over_the_model_life():
    years = np.linspace(2025.0, 2030.0, 61)  # monthly
    for lat, lon in ((35.0844, -106.6504), (51.5074, -0.1278), (-33.8688, 151.2093)):
        d = np.array([declination_deg(lat, lon, 0.0, y) for y in years])
        step = np.diff(d)
        assert np.all(np.abs(step) < 0.03)  # < 0.36 deg/yr everywhere on the way
        assert np.all(np.sign(step) == np.sign(step[0]))  # monotonic: no jumps
        assert np.max(np.abs(np.diff(step))) < 1e-4  # nearly constant rate
        assert abs(d[-1] - d[0]) < 1.5


def test_longitude_wraps_and_pole_is_finite_and_continuous():
    np.testing.assert_allclose(
        field_ned_nt(-80.0, 240.0, 0.0, 2026.0),
        field_ned_nt(-80.0, -120.0, 0.0, 2026.0),
        rtol=0,
        atol=1e-8,
    )
    for pole in (90.0, -90.0):
        at_pole = np.array(field_ned_nt(pole, 0.0, 0.0, 2026.0))
        near = np.array(field_ned_nt(math.copysign(89.99999, pole), 0.0, 0.0, 2026.0))
        assert np.all(np.isfinite(at_pole))
        np.testing.assert_allclose(at_pole, near, rtol=0, atol=0.1)
        # At the pole the horizontal field is one vector; longitude only turns the frame.
        turned = np.array(field_ned_nt(pole, 90.0, 0.0, 2026.0))
        assert math.hypot(*turned[:2]) == pytest.approx(math.hypot(*at_pole[:2]), rel=1e-9)
        assert turned[2] == pytest.approx(at_pole[2], rel=1e-9)


def test_helpers_agree_with_the_vector():
    north, east, down = field_ned_gauss(47.4, 8.5, 500.0, 2026.95)
    assert declination_deg(47.4, 8.5, 500.0, 2026.95) == pytest.approx(
        math.degrees(math.atan2(east, north)), abs=1e-12
    )
    assert inclination_deg(47.4, 8.5, 500.0, 2026.95) == pytest.approx(
        math.degrees(math.atan2(down, math.hypot(north, east))), abs=1e-12
    )
    assert total_intensity_nt(47.4, 8.5, 500.0, 2026.95) == pytest.approx(
        1e5 * math.sqrt(north**2 + east**2 + down**2), rel=1e-12
    )


# --- dates and input validation ---------------------------------------------------


def test_decimal_year():
    assert decimal_year(date(2026, 1, 1)) == 2026.0
    assert decimal_year(date(2026, 12, 13)) == pytest.approx(2026.0 + 346 / 365, abs=1e-12)
    assert decimal_year(datetime(2028, 7, 1, 12)) == pytest.approx(
        2028.0 + 182.5 / 366, abs=1e-12
    )  # leap year
    aware = datetime(2027, 1, 1, 2, 0, tzinfo=timezone(timedelta(hours=2)))
    assert decimal_year(aware) == 2027.0
    assert decimal_year(datetime(2027, 1, 1, tzinfo=UTC)) == 2027.0


def test_non_finite_and_out_of_domain_inputs_are_refused():
    good = (35.0, -106.0, 1500.0, 2026.5)
    for index, name in enumerate(("lat_deg", "lon_deg", "alt_m", "decimal_year")):
        for bad in (math.nan, math.inf, -math.inf):
            args = list(good)
            args[index] = bad
            with pytest.raises(ValueError, match=name):
                field_ned_gauss(*args)
    with pytest.raises(ValueError, match="lat_deg"):
        field_ned_gauss(90.5, 0.0, 0.0, 2026.0)
    with pytest.raises(ValueError, match="alt_m"):
        field_ned_gauss(0.0, 0.0, -2_000.0, 2026.0)
    with pytest.raises(ValueError, match="alt_m"):
        field_ned_gauss(0.0, 0.0, 900_000.0, 2026.0)


def test_dates_outside_the_model_life():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning inside 2025.0-2030.0
        field_ned_gauss(10.0, 20.0, 0.0, 2025.0)
        field_ned_gauss(10.0, 20.0, 0.0, 2030.0)
    with pytest.warns(OutsideValidityWarning, match="2030.0"):
        field_ned_gauss(10.0, 20.0, 0.0, 2030.5)
    with pytest.raises(ValueError, match=r"validity 2025\.0-2030\.0"):
        field_ned_gauss(10.0, 20.0, 0.0, 2031.01)
    with pytest.raises(ValueError, match=r"validity 2025\.0-2030\.0"):
        field_ned_gauss(10.0, 20.0, 0.0, 2024.99)


# --- compiled code ------------------------------------------------------------------

POINTS = [
    (80.0, 0.0, 0.0, 2025.0),
    (-80.0, 240.0, 100_000.0, 2027.5),
    (35.1, -106.6, 1600.0, 2026.9),
]


@pytest.mark.build
def test_compiled_and_interpreted_agree():
    program = (
        "import json, sys; from sitl.environment.magnetic import field_ned_nt; "
        "print(json.dumps([field_ned_nt(*p) for p in json.loads(sys.argv[1])]))"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run(
        [sys.executable, "-c", program, json.dumps(POINTS)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    interpreted = np.array(json.loads(out.stdout))
    compiled = np.array([field_ned_nt(*p) for p in POINTS])
    np.testing.assert_allclose(compiled, interpreted, rtol=1e-12, atol=1e-9)
