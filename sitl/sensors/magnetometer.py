"""The magnetometer: the Earth's field in body FRD [gauss].

The main field in NED comes from the World Magnetic Model (``sitl.environment.magnetic``,
WMM2025) at the aircraft's position and the sample date, and is rotated into the
body by the attitude (b_body = C^T b_ned, C the body -> NED matrix of the truth's
quaternion). The NED field varies by a few nT per km, far below the sensor noise, so
it is evaluated again only when the aircraft has moved ``field_cell_m`` from where it
was last evaluated. Errors as PX4's Gazebo-classic magnetometer plugin (used by its
plane model): white noise, a Gauss-Markov bias; plus a hard-iron offset.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass
from datetime import date

from sitl import frames, frozen
from sitl.constants import DEG, WGS84_SEMI_MAJOR_AXIS_M
from sitl.environment import magnetic
from sitl.model.truth import Truth
from sitl.sensors.faults import FaultEffects
from sitl.sensors.noise import NoiseSpec, Seed
from sitl.sensors.sensor import Sensor

# A field model: (lat [deg], lon [deg], alt [m], decimal year) -> (north, east, down) [G].
FieldModel = Callable[[float, float, float, float], tuple[float, float, float]]

# Gazebo-classic models/plane/plane.sdf.jinja, magnetometer_plugin: pubRate 100,
# noiseDensity 0.0004 G/sqrt(Hz), randomWalk 6.4e-6 G/s/sqrt(Hz), biasCorrelationTime 600 s.
MAG_RATE_HZ = 100.0
MAG_NOISE_DENSITY_GAUSS_PER_SQRT_HZ = 0.4e-3
MAG_BIAS_RANDOM_WALK_GAUSS_PER_S_PER_SQRT_HZ = 6.4e-6
MAG_BIAS_CORRELATION_TIME_S = 600.0

# Default sample date: 2026-06-01 (docs/MODEL.md section 17), inside WMM2025's
# validity (2025-2030).
MAG_DEFAULT_DATE = date(2026, 6, 1)

# Distance [m] the aircraft may move before the NED field is evaluated again: the main
# field's gradient is ~5-20 nT/km (2e-4 G/km at most), below the 4e-3 G per-sample noise.
MAG_FIELD_CELL_M = 1000.0


@dataclass(frozen=True, slots=True)
class MagReading:
    """Magnetometer sample at ``time_s`` [s]: magnetic field, body FRD [gauss]."""

    time_s: float
    field_body_gauss: tuple[float, float, float]


_mag_reading = frozen.constructor(MagReading)


@dataclass(frozen=True)
class MagnetometerConfig:
    """Magnetometer rate, errors, date and field cache."""

    rate_hz: float = MAG_RATE_HZ
    noise_density_gauss_per_sqrt_hz: float = MAG_NOISE_DENSITY_GAUSS_PER_SQRT_HZ
    bias_random_walk_gauss_per_s_per_sqrt_hz: float = MAG_BIAS_RANDOM_WALK_GAUSS_PER_S_PER_SQRT_HZ
    bias_correlation_time_s: float = MAG_BIAS_CORRELATION_TIME_S
    hard_iron_bias_gauss: tuple[float, float, float] = (0.0, 0.0, 0.0)  # body FRD
    date: date = MAG_DEFAULT_DATE
    field_cell_m: float = MAG_FIELD_CELL_M
    latency_s: float = 0.0

    def noise(self) -> NoiseSpec:
        """Per-sample error model at ``rate_hz`` [G]."""
        return NoiseSpec(
            white_sigma=self.noise_density_gauss_per_sqrt_hz * math.sqrt(self.rate_hz),
            bias=self.hard_iron_bias_gauss,
            random_walk=self.bias_random_walk_gauss_per_s_per_sqrt_hz,
            correlation_time_s=self.bias_correlation_time_s,
        )


class Magnetometer(Sensor[MagReading]):
    """Magnetic field in body FRD [gauss]; BIAS faults in gauss (body FRD)."""

    primary_dim = 3

    def __init__(
        self,
        config: MagnetometerConfig | None = None,
        seed: Seed = 0,
        *,
        name: str = "magnetometer",
        noise_scale: float = 1.0,
        field_ned_gauss: FieldModel | None = None,
    ) -> None:
        """A magnetometer of ``field_ned_gauss`` (default: WMM2025), streams keyed by seed, name."""
        self.config = config or MagnetometerConfig()
        if not self.config.field_cell_m >= 0.0:
            raise ValueError(f"field_cell_m must be >= 0, got {self.config.field_cell_m!r}")
        super().__init__(name, self.config.rate_hz, self.config.latency_s)
        self.channel = self.noise_channel(self.config.noise(), 3, "field", seed, noise_scale)
        self.field_model: FieldModel = field_ned_gauss or magnetic.field_ned_gauss
        self.decimal_year = magnetic.decimal_year(self.config.date)
        self.field_evaluations = 0  # how often the field model ran (the cache's misses)
        self._cell_m2 = self.config.field_cell_m**2
        # (lat [deg], lon [deg], alt [m], cos lat, NED field [G]) of the last evaluation
        self._cell: tuple[float, float, float, float, tuple[float, float, float]] | None = None

    def field_ned_gauss(
        self, lat_deg: float, lon_deg: float, alt_m: float
    ) -> tuple[float, float, float]:
        """The NED field [G] at a position, from the cache when within field_cell_m."""
        cell = self._cell
        if cell is not None:
            lat0, lon0, alt0, cos_lat0, field = cell
            north = (lat_deg - lat0) * DEG * WGS84_SEMI_MAJOR_AXIS_M
            dlon = (lon_deg - lon0 + 180.0) % 360.0 - 180.0
            east = dlon * DEG * WGS84_SEMI_MAJOR_AXIS_M * cos_lat0
            up = alt_m - alt0
            if north * north + east * east + up * up <= self._cell_m2:
                return field
        field = self.field_model(lat_deg, lon_deg, alt_m, self.decimal_year)
        field = (float(field[0]), float(field[1]), float(field[2]))
        self.field_evaluations += 1
        self._cell = (lat_deg, lon_deg, alt_m, math.cos(lat_deg * DEG), field)
        return field

    def _field_body_gauss(self, truth: Truth) -> tuple[float, float, float]:
        """The true field in body FRD [G]: C^T b_ned, C of the truth's quaternion."""
        n, e, d = self.field_ned_gauss(truth.lat_deg, truth.lon_deg, truth.alt_msl_m)
        c = frames.quaternion_to_dcm(*truth.quaternion)
        return frames.ned_to_body(c, n, e, d)

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> MagReading:
        """The NED field rotated into the body, plus its errors."""
        body = self._field_body_gauss(truth)
        x, y, z = self.channel.measure(body, effects.noise_scale, effects.bias)
        return MagReading(time_s, (x, y, z))

    def _measure_clean(self, truth: Truth, time_s: float) -> MagReading:
        """The NED field rotated into the body, plus its errors, no faults."""
        return _mag_reading(time_s, self.channel.add3(self._field_body_gauss(truth)))
