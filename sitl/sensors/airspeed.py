"""The differential-pressure airspeed sensor: pitot minus static pressure [Pa].

It measures ``Truth.impact_pressure_pa`` (isentropic, from the true airspeed through
the air mass), which is never negative: only the sensor's noise can take a reading
below zero, as a real sensor's does at rest. MAVLink's HIL_SENSOR.diff_pressure is in
hPa: the bridge converts.
"""

from dataclasses import dataclass

from sitl import frozen
from sitl.model.truth import Truth
from sitl.sensors.faults import FaultEffects
from sitl.sensors.noise import NoiseSpec, Seed
from sitl.sensors.sensor import Sensor

# Sample rate [Hz]: as the barometer (50 Hz; docs/MODEL.md section 18).
AIRSPEED_RATE_HZ = 50.0

# gazebo_airspeed_plugin.cpp: diff_pressure_stddev_ = 0.01 hPa, i.e. 1 Pa.
# (TE MS4525DO +-1 psi: 14 bits over 80 % of 2 psi, ~1.05 Pa per count.)
DIFF_PRESSURE_NOISE_PA = 1.0


@dataclass(frozen=True, slots=True)
class AirspeedReading:
    """Airspeed sensor sample at ``time_s`` [s]: differential pressure [Pa]."""

    time_s: float
    differential_pressure_pa: float


_airspeed_reading = frozen.constructor(AirspeedReading)


@dataclass(frozen=True)
class AirspeedConfig:
    """Airspeed sensor rate and errors."""

    rate_hz: float = AIRSPEED_RATE_HZ
    noise_pa: float = DIFF_PRESSURE_NOISE_PA
    bias_pa: float = 0.0  # zero offset (PX4 calibrates it out on real hardware)
    quantum_pa: float = 0.0  # output resolution; 0: none
    latency_s: float = 0.0

    def noise(self) -> NoiseSpec:
        """Per-sample error model [Pa]."""
        return NoiseSpec(white_sigma=self.noise_pa, bias=self.bias_pa, quantum=self.quantum_pa)


class AirspeedSensor(Sensor[AirspeedReading]):
    """Differential pressure [Pa]; BIAS faults in Pa (a blocked pitot is STUCK)."""

    primary_dim = 1

    def __init__(
        self,
        config: AirspeedConfig | None = None,
        seed: Seed = 0,
        *,
        name: str = "airspeed",
        noise_scale: float = 1.0,
    ) -> None:
        """An airspeed sensor whose error stream is keyed by (seed, name)."""
        self.config = config or AirspeedConfig()
        super().__init__(name, self.config.rate_hz, self.config.latency_s)
        self.channel = self.noise_channel(
            self.config.noise(), 1, "differential-pressure", seed, noise_scale
        )

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> AirspeedReading:
        """Impact pressure plus its errors."""
        (dp,) = self.channel.measure((truth.impact_pressure_pa,), effects.noise_scale, effects.bias)
        return AirspeedReading(time_s, dp)

    def _measure_clean(self, truth: Truth, time_s: float) -> AirspeedReading:
        """Impact pressure plus its errors, no faults."""
        return _airspeed_reading(time_s, self.channel.add1(truth.impact_pressure_pa))
