"""The inertial measurement unit: accelerometer and gyroscope, body FRD.

Two sensors of one MEMS IMU, each with its own error streams and faults:

- accelerometer: specific force (acceleration minus gravity) in body FRD [m/s^2],
  about (0, 0, -9.81) at rest, from ``Truth.specific_force_body_mps2``;
- gyroscope: angular rate of the body in body FRD [rad/s], from
  ``Truth.angular_rate_body_radps``.

Error parameters are those of PX4's Gazebo-classic IMU plugin
(PX4-SITL_gazebo-classic ``include/gazebo_imu_plugin.h``: the ADIS16448 datasheet
values doubled), which its plane model uses unchanged, and the continuous densities
are turned into per-sample values for the IMU rate (Kalibr's convention). The one
change is the accelerometer's turn-on bias (see ACCEL_TURN_ON_BIAS_SIGMA_MPS2).
"""

from dataclasses import dataclass

from sitl import frozen
from sitl.constants import DEG
from sitl.model.truth import Truth
from sitl.sensors.faults import FaultEffects
from sitl.sensors.noise import NoiseSpec, Seed, white_sigma_from_density
from sitl.sensors.sensor import Sensor

# PX4's IMU integration rate: parameter IMU_INTEG_RATE, default 250 Hz, and the rate of
# HIL_SENSOR that PX4 SITL expects (docs/PROTOCOL.md section 1).
IMU_RATE_HZ = 250.0

# Gazebo-classic gazebo_imu_plugin.h, kDefaultAdis* (ADIS16448 x 2):
GYRO_NOISE_DENSITY_RADPS_PER_SQRT_HZ = 2.0 * 35.0 / 3600.0 * DEG  # 2 x 35 deg/h/sqrt(Hz)
GYRO_BIAS_RANDOM_WALK_RADPS2_PER_SQRT_HZ = 2.0 * 4.0 / 3600.0 * DEG  # 2 x 4 deg/h/sqrt(s)
GYRO_BIAS_CORRELATION_TIME_S = 1000.0
GYRO_TURN_ON_BIAS_SIGMA_RADPS = 0.5 * DEG
ACCEL_NOISE_DENSITY_MPS2_PER_SQRT_HZ = 2.0 * 2.0e-3
ACCEL_BIAS_RANDOM_WALK_MPS3_PER_SQRT_HZ = 2.0 * 3.0e-3
ACCEL_BIAS_CORRELATION_TIME_S = 300.0

# Accelerometer turn-on bias std [m/s^2]. Gazebo's 20 mg (0.196 m/s^2) per axis would
# trip PX4's "High Accelerometer Bias" arming check (|bias| > 0.75 EKF2_ABL_LIM =
# 0.75 x 0.4 = 0.3 m/s^2, estimatorCheck.cpp) for about one seed in three. We take the
# residual of a calibrated IMU instead: a quarter of that limit, so a 4-sigma draw arms.
PX4_ACCEL_BIAS_ARMING_LIMIT_MPS2 = 0.75 * 0.4
ACCEL_TURN_ON_BIAS_SIGMA_MPS2 = PX4_ACCEL_BIAS_ARMING_LIMIT_MPS2 / 4.0


@dataclass(frozen=True, slots=True)
class AccelReading:
    """Accelerometer sample at ``time_s`` [s]: specific force, body FRD [m/s^2]."""

    time_s: float
    specific_force_body_mps2: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class GyroReading:
    """Gyroscope sample at ``time_s`` [s]: angular rate, body FRD [rad/s]."""

    time_s: float
    angular_rate_body_radps: tuple[float, float, float]


_accel_reading = frozen.constructor(AccelReading)
_gyro_reading = frozen.constructor(GyroReading)


@dataclass(frozen=True)
class AccelerometerConfig:
    """Accelerometer rate and errors (per axis, body FRD)."""

    rate_hz: float = IMU_RATE_HZ
    noise_density_mps2_per_sqrt_hz: float = ACCEL_NOISE_DENSITY_MPS2_PER_SQRT_HZ
    bias_random_walk_mps3_per_sqrt_hz: float = ACCEL_BIAS_RANDOM_WALK_MPS3_PER_SQRT_HZ
    bias_correlation_time_s: float = ACCEL_BIAS_CORRELATION_TIME_S
    turn_on_bias_sigma_mps2: float = ACCEL_TURN_ON_BIAS_SIGMA_MPS2
    bias_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant offset
    quantum_mps2: float = 0.0  # output resolution; 0: none
    latency_s: float = 0.0

    def noise(self) -> NoiseSpec:
        """The per-sample error model at ``rate_hz``."""
        return NoiseSpec(
            white_sigma=white_sigma_from_density(self.noise_density_mps2_per_sqrt_hz, self.rate_hz),
            bias=self.bias_mps2,
            turn_on_sigma=self.turn_on_bias_sigma_mps2,
            random_walk=self.bias_random_walk_mps3_per_sqrt_hz,
            correlation_time_s=self.bias_correlation_time_s,
            quantum=self.quantum_mps2,
        )


@dataclass(frozen=True)
class GyroscopeConfig:
    """Gyroscope rate and errors (per axis, body FRD)."""

    rate_hz: float = IMU_RATE_HZ
    noise_density_radps_per_sqrt_hz: float = GYRO_NOISE_DENSITY_RADPS_PER_SQRT_HZ
    bias_random_walk_radps2_per_sqrt_hz: float = GYRO_BIAS_RANDOM_WALK_RADPS2_PER_SQRT_HZ
    bias_correlation_time_s: float = GYRO_BIAS_CORRELATION_TIME_S
    turn_on_bias_sigma_radps: float = GYRO_TURN_ON_BIAS_SIGMA_RADPS
    bias_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)  # constant offset
    quantum_radps: float = 0.0  # output resolution; 0: none
    latency_s: float = 0.0

    def noise(self) -> NoiseSpec:
        """The per-sample error model at ``rate_hz``."""
        return NoiseSpec(
            white_sigma=white_sigma_from_density(
                self.noise_density_radps_per_sqrt_hz, self.rate_hz
            ),
            bias=self.bias_radps,
            turn_on_sigma=self.turn_on_bias_sigma_radps,
            random_walk=self.bias_random_walk_radps2_per_sqrt_hz,
            correlation_time_s=self.bias_correlation_time_s,
            quantum=self.quantum_radps,
        )


class Accelerometer(Sensor[AccelReading]):
    """Specific force in body FRD [m/s^2]; BIAS faults in m/s^2."""

    primary_dim = 3

    def __init__(
        self,
        config: AccelerometerConfig | None = None,
        seed: Seed = 0,
        *,
        name: str = "accelerometer",
        noise_scale: float = 1.0,
    ) -> None:
        """An accelerometer whose error streams are keyed by (seed, name)."""
        self.config = config or AccelerometerConfig()
        super().__init__(name, self.config.rate_hz, self.config.latency_s)
        self.channel = self.noise_channel(
            self.config.noise(), 3, "specific-force", seed, noise_scale
        )

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> AccelReading:
        """Specific force plus its errors."""
        x, y, z = self.channel.measure(
            truth.specific_force_body_mps2, effects.noise_scale, effects.bias
        )
        return AccelReading(time_s, (x, y, z))

    def _measure_clean(self, truth: Truth, time_s: float) -> AccelReading:
        """Specific force plus its errors, no faults (the reading of every step)."""
        return _accel_reading(time_s, self.channel.add3(truth.specific_force_body_mps2))


class Gyroscope(Sensor[GyroReading]):
    """Angular rate in body FRD [rad/s]; BIAS faults in rad/s."""

    primary_dim = 3

    def __init__(
        self,
        config: GyroscopeConfig | None = None,
        seed: Seed = 0,
        *,
        name: str = "gyroscope",
        noise_scale: float = 1.0,
    ) -> None:
        """A gyroscope whose error streams are keyed by (seed, name)."""
        self.config = config or GyroscopeConfig()
        super().__init__(name, self.config.rate_hz, self.config.latency_s)
        self.channel = self.noise_channel(self.config.noise(), 3, "angular-rate", seed, noise_scale)

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> GyroReading:
        """Angular rate plus its errors."""
        x, y, z = self.channel.measure(
            truth.angular_rate_body_radps, effects.noise_scale, effects.bias
        )
        return GyroReading(time_s, (x, y, z))

    def _measure_clean(self, truth: Truth, time_s: float) -> GyroReading:
        """Angular rate plus its errors, no faults (the reading of every step)."""
        return _gyro_reading(time_s, self.channel.add3(truth.angular_rate_body_radps))
