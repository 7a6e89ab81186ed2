"""The barometer: static pressure [Pa] and air temperature [K].

It measures ``Truth.static_pressure_pa`` and ``Truth.temperature_k``: the chosen
atmosphere (ISA 1976 by default) at the aircraft's altitude, where the sensor sits.
MAVLink wants hPa and deg C: the bridge converts. Pressure errors: white noise as
PX4's Gazebo-classic barometer plugin ("1 Pa RMS noise") plus a slow drift, a
Gauss-Markov process of a few Pa (the relative accuracy of a MEMS barometer).
"""

from dataclasses import dataclass

from sitl import frozen
from sitl.model.truth import Truth
from sitl.sensors.faults import FaultEffects
from sitl.sensors.noise import NoiseSpec, Seed, random_walk_for_steady_state
from sitl.sensors.sensor import Sensor

# Gazebo-classic models/plane/plane.sdf.jinja: barometer_plugin <pubRate>50</pubRate>
# ("averages the supported Baro device ODR in PX4", gazebo_barometer_plugin.h).
BARO_RATE_HZ = 50.0

# gazebo_barometer_plugin.cpp: "abs_pressure_noise = 1.0f * y1; // 1 Pa RMS noise".
# (MS5611-01BA03 datasheet: 0.012 mbar = 1.2 Pa RMS resolution at OSR 4096.)
BARO_PRESSURE_NOISE_PA = 1.0

# Drift: Bosch BMP388 datasheet (BST-BMP388-DS001), relative pressure accuracy
# +-0.08 hPa (+-0.66 m) at 25-40 deg C, taken as one sigma; over minutes (our choice
# of tau: the time scale of temperature changes in flight).
BARO_DRIFT_SIGMA_PA = 8.0
BARO_DRIFT_CORRELATION_TIME_S = 600.0

# Temperature noise [K]: MS5611-01BA03 temperature resolution, 0.002 deg C at OSR 4096,
# rounded up to 0.01 K for a die that follows the air with some lag.
BARO_TEMPERATURE_NOISE_K = 0.01


@dataclass(frozen=True, slots=True)
class BaroReading:
    """Barometer sample at ``time_s`` [s]: static pressure [Pa], temperature [K]."""

    time_s: float
    pressure_pa: float
    temperature_k: float


_baro_reading = frozen.constructor(BaroReading)


@dataclass(frozen=True)
class BarometerConfig:
    """Barometer rate and errors."""

    rate_hz: float = BARO_RATE_HZ
    pressure_noise_pa: float = BARO_PRESSURE_NOISE_PA
    pressure_drift_sigma_pa: float = BARO_DRIFT_SIGMA_PA
    pressure_drift_correlation_time_s: float = BARO_DRIFT_CORRELATION_TIME_S
    pressure_bias_pa: float = 0.0  # constant offset
    pressure_quantum_pa: float = 0.0  # output resolution; 0: none
    temperature_noise_k: float = BARO_TEMPERATURE_NOISE_K
    temperature_bias_k: float = 0.0
    latency_s: float = 0.0

    def pressure_noise(self) -> NoiseSpec:
        """Per-sample pressure error model [Pa]; the drift starts from its stationary law."""
        return NoiseSpec(
            white_sigma=self.pressure_noise_pa,
            bias=self.pressure_bias_pa,
            turn_on_sigma=self.pressure_drift_sigma_pa,
            random_walk=random_walk_for_steady_state(
                self.pressure_drift_sigma_pa, self.pressure_drift_correlation_time_s
            ),
            correlation_time_s=self.pressure_drift_correlation_time_s,
            quantum=self.pressure_quantum_pa,
        )

    def temperature_noise(self) -> NoiseSpec:
        """Per-sample temperature error model [K]."""
        return NoiseSpec(white_sigma=self.temperature_noise_k, bias=self.temperature_bias_k)


class Barometer(Sensor[BaroReading]):
    """Static pressure [Pa] and temperature [K]; BIAS faults in Pa."""

    primary_dim = 1

    def __init__(
        self,
        config: BarometerConfig | None = None,
        seed: Seed = 0,
        *,
        name: str = "barometer",
        noise_scale: float = 1.0,
    ) -> None:
        """A barometer whose error streams are keyed by (seed, name)."""
        self.config = config or BarometerConfig()
        super().__init__(name, self.config.rate_hz, self.config.latency_s)
        self.pressure = self.noise_channel(
            self.config.pressure_noise(), 1, "pressure", seed, noise_scale
        )
        self.temperature = self.noise_channel(
            self.config.temperature_noise(), 1, "temperature", seed, noise_scale
        )

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> BaroReading:
        """Pressure and temperature plus their errors."""
        (pressure,) = self.pressure.measure(
            (truth.static_pressure_pa,), effects.noise_scale, effects.bias
        )
        (temperature,) = self.temperature.measure((truth.temperature_k,), effects.noise_scale)
        return BaroReading(time_s, pressure, temperature)

    def _measure_clean(self, truth: Truth, time_s: float) -> BaroReading:
        """Pressure and temperature plus their errors, no faults."""
        pressure = self.pressure.add1(truth.static_pressure_pa)
        return _baro_reading(time_s, pressure, self.temperature.add1(truth.temperature_k))
