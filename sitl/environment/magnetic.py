"""The Earth's main magnetic field: the World Magnetic Model WMM2025.

Model: WMM2025 of NOAA's National Centers for Environmental Information and the
British Geological Survey (released 2024-12-17): Gauss coefficients g, h [nT] and
their linear secular variation [nT/yr] to degree and order 12, epoch 2025.0, valid
2025.0-2030.0. The coefficients are the public-domain file ``sitl/environment/data/WMM2025.COF``
(NOAA's ``WMM.COF``, as NOAA's PyPI package ``wmm-calculator`` 1.4.4 ships it; see
``sitl/environment/data/README.md``). PX4's EKF2 checks the magnetometer against tables sampled
from the WMM, so the simulated field must be this one.

Synthesis, after the equations of the WMM technical reports (NOAA/BGS):

1. geodetic latitude and height on WGS-84 -> geocentric radius and latitude;
2. coefficients at the date: g(t) = g(2025.0) + (t - 2025.0) dg/dt, likewise h;
3. field of the potential in geocentric spherical coordinates, with Schmidt
   semi-normalised associated Legendre functions, reference radius 6371.2 km;
4. rotation by the difference of geocentric and geodetic latitude back to the
   geodetic local frame.

Frame and units: the result is WMM's (X, Y, Z) = (north, east, down) in the local
geodetic NED frame (down along the WGS-84 ellipsoid normal, north along the meridian),
the frame in which an autopilot reads GPS latitude and longitude. Angles in degrees,
heights in metres above the WGS-84 ellipsoid (WMM's "height"; MSL instead of it is
off by the geoid, at most ~100 m, a few nT), times as decimal years (UTC), field in nT
or gauss (1 G = 1e5 nT). Only the main (core) field: no crustal anomalies, no external
fields.
"""

import math
import warnings
from dataclasses import dataclass
from datetime import UTC, date, datetime
from importlib import resources

import numpy as np

from sitl.compile.jit import kernel
from sitl.constants import DEG, WGS84_E2, WGS84_SEMI_MAJOR_AXIS_M

NT_PER_GAUSS = 1.0e5  # 1 G = 1e-4 T = 1e5 nT

# Geomagnetic reference radius [m] of the WMM (and IGRF) potential expansion.
WMM_REFERENCE_RADIUS_M = 6_371_200.0

# Domain of the WMM (technical report): heights from -1 km to 850 km above the ellipsoid.
WMM_MIN_HEIGHT_M = -1_000.0
WMM_MAX_HEIGHT_M = 850_000.0

# Grace after the end of a model's life: accepted with a warning, refused after that [yr].
GRACE_YEARS = 1.0

# Below this sine of the geocentric colatitude (6 micrometres from the axis) the east
# component's 1/sin(theta) is evaluated just off the pole, along the given meridian.
_POLE_SIN_THETA = 1.0e-12


class OutsideValidityWarning(UserWarning):
    """A date past a magnetic model's validity, inside the grace period."""


@dataclass(frozen=True)
class GeomagneticModel:
    """A spherical-harmonic main-field model with linear secular variation.

    Coefficient arrays are indexed [n, m] (degree, order), shape (N + 1, N + 1), with
    zeros where m > n and for n = 0. g, h in nT; their rates in nT/yr.
    """

    name: str
    epoch_year: float
    release_date: str
    g_nt: np.ndarray
    h_nt: np.ndarray
    g_rate_ntpyr: np.ndarray
    h_rate_ntpyr: np.ndarray
    valid_from_year: float
    valid_to_year: float

    @property
    def degree(self) -> int:
        """Maximum degree (and order) N of the expansion."""
        return int(self.g_nt.shape[0]) - 1


def parse_cof(text: str) -> GeomagneticModel:
    """A model from the text of a WMM ``.COF`` file.

    Format (WMM software): a header ``epoch name release-date``, then one line
    ``n m g h dg/dt dh/dt`` per coefficient, ended by a line of nines. The model is
    valid for five years from its epoch, as every WMM.
    """
    lines = [line for line in text.splitlines() if line.strip()]
    header = lines[0].split()
    if len(header) < 2:
        raise ValueError(f"not a WMM coefficient file: header {lines[0]!r}")
    epoch = float(header[0])
    rows: list[tuple[int, int, float, float, float, float]] = []
    for line in lines[1:]:
        if line.strip().startswith("9999"):
            break
        fields = line.split()
        if len(fields) != 6:
            raise ValueError(f"corrupt coefficient line {line!r}")
        n, m = int(fields[0]), int(fields[1])
        if n < 1 or not 0 <= m <= n:
            raise ValueError(f"degree/order out of range in {line!r}")
        g, h, g_rate, h_rate = (float(value) for value in fields[2:])
        rows.append((n, m, g, h, g_rate, h_rate))
    if not rows:
        raise ValueError("no coefficients in the file")
    degree = max(row[0] for row in rows)
    if len(rows) != degree * (degree + 3) // 2:
        raise ValueError(f"{len(rows)} coefficients, a degree-{degree} model has more")
    arrays = np.zeros((4, degree + 1, degree + 1))
    for n, m, *values in rows:
        arrays[:, n, m] = values
    arrays.flags.writeable = False
    return GeomagneticModel(
        name=header[1],
        epoch_year=epoch,
        release_date=header[2] if len(header) > 2 else "",
        g_nt=arrays[0],
        h_nt=arrays[1],
        g_rate_ntpyr=arrays[2],
        h_rate_ntpyr=arrays[3],
        valid_from_year=epoch,
        valid_to_year=epoch + 5.0,
    )


def load_wmm2025() -> GeomagneticModel:
    """WMM2025 from the package data (works from an installed wheel, not only a checkout)."""
    text = (
        resources.files("sitl.environment")
        .joinpath("data", "WMM2025.COF")
        .read_text(encoding="ascii")
    )
    return parse_cof(text)


WMM2025 = load_wmm2025()


@kernel
def _field_nt(
    g: np.ndarray,
    h: np.ndarray,
    g_rate: np.ndarray,
    h_rate: np.ndarray,
    years_since_epoch: float,
    lat_rad: float,
    lon_rad: float,
    height_m: float,
) -> tuple[float, float, float]:
    """Main field (north, east, down) [nT] in the geodetic NED frame.

    Coefficients [nT] and rates [nT/yr] indexed [n, m]; geodetic latitude and
    longitude [rad], height above the WGS-84 ellipsoid [m], years since the epoch.
    """
    # Geodetic -> geocentric spherical on WGS-84.
    sin_lat = math.sin(lat_rad)
    cos_lat = math.cos(lat_rad)
    prime_vertical_m = WGS84_SEMI_MAJOR_AXIS_M / math.sqrt(1.0 - WGS84_E2 * sin_lat * sin_lat)
    p = (prime_vertical_m + height_m) * cos_lat
    z = (prime_vertical_m * (1.0 - WGS84_E2) + height_m) * sin_lat
    r = math.hypot(p, z)
    lat_geocentric = math.atan2(z, p)
    cos_theta = z / r  # theta: geocentric colatitude
    sin_theta = p / r
    if sin_theta < _POLE_SIN_THETA:
        sin_theta = _POLE_SIN_THETA
        cos_theta = math.copysign(math.sqrt(1.0 - sin_theta * sin_theta), cos_theta)

    # Sums over degree n and order m. The outer loop runs over m so that the Schmidt
    # semi-normalised P_n^m(cos theta) and dP_n^m/dtheta follow from scalar recursions:
    # the sectoral P_m^m from P_(m-1)^(m-1), then P_n^m from P_(n-1)^m and P_(n-2)^m.
    degree = g.shape[0] - 1
    a_over_r = WMM_REFERENCE_RADIUS_M / r
    north_c = 0.0  # X' = -B_theta
    east_c = 0.0  # Y' * sin(theta) = B_lambda * sin(theta)
    down_c = 0.0  # Z' = -B_r
    p_mm = 1.0  # P_0^0
    dp_mm = 0.0
    for m in range(degree + 1):
        if m > 0:
            k = 1.0 if m == 1 else math.sqrt((2.0 * m - 1.0) / (2.0 * m))
            p_mm, dp_mm = k * sin_theta * p_mm, k * (cos_theta * p_mm + sin_theta * dp_mm)
        cos_ml = math.cos(m * lon_rad)
        sin_ml = math.sin(m * lon_rad)
        p_n, dp_n = p_mm, dp_mm  # P_n^m at n = m
        p_prev, dp_prev = 0.0, 0.0  # P_(n-1)^m, zero at n = m
        for n in range(m, degree + 1):
            if n > m:
                b = math.sqrt((n - 1.0) ** 2 - m * m)
                c = math.sqrt(float(n * n - m * m))
                p_next = ((2.0 * n - 1.0) * cos_theta * p_n - b * p_prev) / c
                dp_next = ((2.0 * n - 1.0) * (cos_theta * dp_n - sin_theta * p_n) - b * dp_prev) / c
                p_prev, dp_prev = p_n, dp_n
                p_n, dp_n = p_next, dp_next
            if n == 0:
                continue
            g_nm = g[n, m] + years_since_epoch * g_rate[n, m]
            h_nm = h[n, m] + years_since_epoch * h_rate[n, m]
            radial = a_over_r ** (n + 2)
            cosine_part = g_nm * cos_ml + h_nm * sin_ml
            north_c += radial * cosine_part * dp_n
            east_c += radial * m * (g_nm * sin_ml - h_nm * cos_ml) * p_n
            down_c -= radial * (n + 1.0) * cosine_part * p_n
    east_c /= sin_theta

    # Geocentric -> geodetic local frame: a rotation about east by the latitude difference.
    psi = lat_geocentric - lat_rad
    north = north_c * math.cos(psi) - down_c * math.sin(psi)
    down = north_c * math.sin(psi) + down_c * math.cos(psi)
    return north, east_c, down


def _check_inputs(
    lat_deg: float, lon_deg: float, alt_m: float, year: float, model: GeomagneticModel
) -> None:
    """Raise ValueError for inputs outside the model; warn inside the grace period."""
    for name, value in (
        ("lat_deg", lat_deg),
        ("lon_deg", lon_deg),
        ("alt_m", alt_m),
        ("decimal_year", year),
    ):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if not -90.0 <= lat_deg <= 90.0:
        raise ValueError(f"lat_deg must be in [-90, 90], got {lat_deg!r}")
    if not WMM_MIN_HEIGHT_M <= alt_m <= WMM_MAX_HEIGHT_M:
        raise ValueError(
            f"alt_m {alt_m!r} is outside the WMM's domain "
            f"[{WMM_MIN_HEIGHT_M:g}, {WMM_MAX_HEIGHT_M:g}] m above the WGS-84 ellipsoid"
        )
    last_year = model.valid_to_year + GRACE_YEARS
    if not model.valid_from_year <= year <= last_year:
        raise ValueError(
            f"decimal_year {year!r} is outside {model.name}'s validity "
            f"{model.valid_from_year:.1f}-{model.valid_to_year:.1f} "
            f"(accepted with a warning up to {last_year:.1f}); a newer model is needed"
        )
    if year > model.valid_to_year:
        warnings.warn(
            f"decimal_year {year:.3f} is past {model.name}'s validity "
            f"({model.valid_to_year:.1f}); the field is extrapolated",
            OutsideValidityWarning,
            stacklevel=3,
        )


def field_ned_nt(
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    decimal_year: float,
    *,
    model: GeomagneticModel = WMM2025,
) -> tuple[float, float, float]:
    """Main field (north, east, down) [nT] in the local geodetic NED frame (WMM's X, Y, Z).

    Geodetic latitude and longitude [deg] on WGS-84, height above the ellipsoid [m],
    date as a decimal year (see ``decimal_year``). Raises ValueError for non-finite
    inputs, latitudes beyond +-90 deg, heights outside -1 km..850 km, and dates outside
    the model's validity plus one year's grace (which warns).
    """
    lat_deg, lon_deg, alt_m, decimal_year = (
        float(lat_deg),
        float(lon_deg),
        float(alt_m),
        float(decimal_year),
    )
    _check_inputs(lat_deg, lon_deg, alt_m, decimal_year, model)
    return _field_nt(
        model.g_nt,
        model.h_nt,
        model.g_rate_ntpyr,
        model.h_rate_ntpyr,
        decimal_year - model.epoch_year,
        lat_deg * DEG,
        lon_deg * DEG,
        alt_m,
    )


def field_ned_gauss(
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    decimal_year: float,
    *,
    model: GeomagneticModel = WMM2025,
) -> tuple[float, float, float]:
    """Main field (north, east, down) [gauss] in the local geodetic NED frame.

    The unit of MAVLink's HIL_SENSOR magnetometer fields. Inputs as ``field_ned_nt``.
    """
    north, east, down = field_ned_nt(lat_deg, lon_deg, alt_m, decimal_year, model=model)
    return north / NT_PER_GAUSS, east / NT_PER_GAUSS, down / NT_PER_GAUSS


def declination_deg(
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    decimal_year: float,
    *,
    model: GeomagneticModel = WMM2025,
) -> float:
    """Magnetic declination D [deg], east of true north positive, in (-180, 180].

    Inputs as ``field_ned_nt``. Near the magnetic poles, where the horizontal field
    is below ~2000 nT (WMM's "blackout zone"), D is valid but of little use.
    """
    north, east, _ = field_ned_nt(lat_deg, lon_deg, alt_m, decimal_year, model=model)
    return math.degrees(math.atan2(east, north))


def inclination_deg(
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    decimal_year: float,
    *,
    model: GeomagneticModel = WMM2025,
) -> float:
    """Magnetic inclination (dip) I [deg], positive when the field points down.

    Inputs as ``field_ned_nt``.
    """
    north, east, down = field_ned_nt(lat_deg, lon_deg, alt_m, decimal_year, model=model)
    return math.degrees(math.atan2(down, math.hypot(north, east)))


def total_intensity_nt(
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    decimal_year: float,
    *,
    model: GeomagneticModel = WMM2025,
) -> float:
    """Total intensity F = |B| [nT]. Inputs as ``field_ned_nt``."""
    north, east, down = field_ned_nt(lat_deg, lon_deg, alt_m, decimal_year, model=model)
    return math.sqrt(north * north + east * east + down * down)


def decimal_year(when: date | datetime) -> float:
    """The decimal year of a date or time, as the WMM software counts it.

    year + (time since 1 January 00:00) / (length of that year), in UTC; a date is
    taken at 00:00, a naive datetime as UTC, an aware one converted to UTC. Leap
    seconds are ignored (as the WMM software does).
    """
    if isinstance(when, datetime):
        if when.tzinfo is not None:
            when = when.astimezone(UTC).replace(tzinfo=None)
        moment = when
    else:
        moment = datetime(when.year, when.month, when.day)
    start = datetime(moment.year, 1, 1)
    end = datetime(moment.year + 1, 1, 1)
    return moment.year + (moment - start).total_seconds() / (end - start).total_seconds()
