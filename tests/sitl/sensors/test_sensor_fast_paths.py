"""The sensors' fast paths give what the long way gives, to the bit.

- a channel's errors are drawn a chunk at a time and computed in one compiled call
  (``error_chunk``): the numbers of the numpy expressions, whatever the chunk size;
- ``add1`` / ``add3`` (no faults) give what ``measure`` gives;
- each sensor's ``_measure_clean`` gives its ``_measure`` without faults;
- ``SensorSuite.sample`` gives the readings of ``update`` on every sensor, and a seeded
  suite gives, to the last bit, the readings the sensors gave before these fast paths
  (a digest recorded with that code).
"""

import dataclasses
import hashlib
import math

import numpy as np
import pytest

from sitl.model.truth import Truth
from sitl.sensors import (
    SENSOR_NAMES,
    AccelerometerConfig,
    AirspeedConfig,
    BarometerConfig,
    Fault,
    GpsConfig,
    GyroscopeConfig,
    MagnetometerConfig,
    NoiseChannel,
    NoiseSpec,
    SensorSuite,
    SensorSuiteConfig,
)
from sitl.sensors.faults import NO_FAULTS
from sitl.sensors.noise import error_chunk, gauss_markov_path, generator, stream_seed

DT_S = 0.004  # the physics step of PX4 lockstep (250 Hz)


def moving_truth(k: int, dt_s: float = DT_S) -> Truth:
    """A truth at step k of an aircraft that climbs, turns, rolls and drifts (not physics)."""
    t = k * dt_s
    roll = 0.3 * math.sin(0.7 * t)
    half_yaw = 0.5 * (0.2 * t)
    q = (
        math.cos(half_yaw) * math.cos(0.5 * roll),
        math.cos(half_yaw) * math.sin(0.5 * roll),
        math.sin(half_yaw) * 0.1,
        math.sin(half_yaw),
    )
    norm = math.sqrt(sum(x * x for x in q))
    return Truth(
        time_s=t,
        specific_force_body_mps2=(0.1 * math.sin(t), 0.2 * math.cos(3 * t), -9.8 + 0.05 * t),
        angular_rate_body_radps=(0.01 * math.sin(5 * t), -0.02, 0.03 * math.cos(t)),
        quaternion=(q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm),
        lat_deg=35.0 + 0.0004 * t,
        lon_deg=-106.0 + 0.0003 * t,
        alt_msl_m=1800.0 + 3.0 * t,
        velocity_ned_mps=(44.0, 27.0 + 0.1 * t, -3.0),
        static_pressure_pa=82000.0 - 30.0 * t,
        temperature_k=276.0 - 0.02 * t,
        air_density_kgpm3=1.0,
        true_airspeed_mps=50.0,
        impact_pressure_pa=1500.0 + 2.0 * math.sin(t),
        wind_ned_mps=(0.0, 0.0, 0.0),
        ground_alt_msl_m=None,
    )


def linear_field(lat: float, lon: float, alt: float, year: float) -> tuple[float, float, float]:
    """A made-up NED field [G] that changes with the position (no WMM in these tests)."""
    return (0.22 + 0.001 * (lat - 35.0), 0.04 + 0.001 * (lon + 106.0), 0.41)


def digest(readings: list) -> str:
    """sha256 of the readings' types and exact field values (repr of floats round-trips)."""
    h = hashlib.sha256()
    for r in readings:
        h.update(type(r).__name__.encode())
        h.update(repr(dataclasses.astuple(r)).encode())
    return h.hexdigest()


# --- the error streams --------------------------------------------------------


def test_normals_drawn_in_blocks_are_the_normals_drawn_one_at_a_time():
    block = generator(stream_seed(4, "block")).standard_normal((300, 3))
    rng = generator(stream_seed(4, "block"))
    single = np.array([rng.standard_normal(3) for _ in range(300)])
    assert np.array_equal(block, single)


def test_error_chunk_is_the_numpy_expressions_to_the_bit():
    rng = np.random.default_rng(8)
    start, walk, white = rng.normal(size=3), rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    walk_q, sigma, bias = np.array([0.1, 0.0, 2.0]), np.array([0.5, 1.5, 0.0]), rng.normal(size=3)
    phi = math.exp(-0.004 / 3.0)
    chunk_bias, chunk_white, total, end = error_chunk(start, phi, walk, walk_q, bias, white, sigma)
    path = gauss_markov_path(start, phi, walk * walk_q)
    assert np.array_equal(chunk_bias, path + bias)
    assert np.array_equal(chunk_white, white * sigma)
    assert np.array_equal(total, (path + bias) + white * sigma)
    assert np.array_equal(end, path[-1])


@pytest.mark.parametrize("quantum", [0.0, 0.05])
@pytest.mark.parametrize("dim", [1, 3])
def test_add_without_faults_is_measure(dim, quantum):
    spec = NoiseSpec(
        white_sigma=0.3, bias=0.2, turn_on_sigma=1.0, random_walk=0.4, correlation_time_s=2.0
    )
    spec = dataclasses.replace(spec, quantum=quantum)
    fast = NoiseChannel(spec, dim, DT_S, stream_seed(3, "c"), chunk=7)
    slow = NoiseChannel(spec, dim, DT_S, stream_seed(3, "c"), chunk=256)
    for k in range(600):  # across many refills of the small chunk
        true = tuple(float(k + j) for j in range(dim))
        expected = slow.measure(true)
        got = fast.add1(true[0]) if dim == 1 else fast.add3(true)
        assert (got,) == expected if dim == 1 else got == expected
        assert np.array_equal(fast.bias_state, slow.bias_state)


def test_faults_draw_the_same_stream_as_the_fast_path():
    spec = NoiseSpec(white_sigma=0.3, random_walk=0.4, correlation_time_s=2.0)
    a = NoiseChannel(spec, 3, DT_S, stream_seed(5, "f"), chunk=5)
    b = NoiseChannel(spec, 3, DT_S, stream_seed(5, "f"), chunk=5)
    for k in range(40):  # a noise fault now and then: the samples after it line up again
        if k % 7 == 3:
            assert a.measure((1.0, 2.0, 3.0), 2.0, (0.5, 0.5, 0.5)) == b.measure(
                (1.0, 2.0, 3.0), 2.0, (0.5, 0.5, 0.5)
            )
        else:
            assert a.add3((1.0, 2.0, 3.0)) == b.measure((1.0, 2.0, 3.0))


# --- readings and sensors -----------------------------------------------------


@pytest.mark.parametrize("name", ["accel", "gyro", "mag", "baro", "airspeed", "gps"])
def test_each_sensors_clean_measurement_is_its_measurement_without_faults(name):
    config = SensorSuiteConfig(seed=12)
    fast = SensorSuite(config, field_ned_gauss=linear_field)[name]
    slow = SensorSuite(config, field_ned_gauss=linear_field)[name]
    for k in range(0, 3000, 3):
        truth = moving_truth(k)
        assert fast._measure_clean(truth, truth.time_s) == slow._measure(
            truth, truth.time_s, NO_FAULTS
        )


# --- the suite ----------------------------------------------------------------


def odd_config() -> SensorSuiteConfig:
    """Rates that are no divisors of the step rate, latencies, quanta, a noise scale."""
    return SensorSuiteConfig(
        seed=7,
        noise_scale=0.6,
        accelerometer=AccelerometerConfig(rate_hz=180.0, quantum_mps2=0.02, latency_s=0.003),
        gyroscope=GyroscopeConfig(quantum_radps=1e-4, bias_radps=(0.01, 0.0, -0.02)),
        magnetometer=MagnetometerConfig(rate_hz=75.0, latency_s=0.01, field_cell_m=20.0),
        barometer=BarometerConfig(rate_hz=33.0, pressure_quantum_pa=0.5, latency_s=0.05),
        airspeed=AirspeedConfig(rate_hz=37.0, quantum_pa=0.25, latency_s=0.013, bias_pa=1.5),
        gps=GpsConfig(rate_hz=7.0, latency_s=0.2),
    )


def with_faults(suite: SensorSuite) -> SensorSuite:
    """Every kind of fault on some sensor, on its own interval (seconds)."""
    suite.inject("gps", Fault.gps_loss(3.0, 4.5))
    suite.inject("accel", Fault.stuck(1.0, 1.5))
    suite.inject("gyro", Fault.biased(0.01, 2.0, 3.0))
    suite.inject("mag", Fault.noisy(3.0, 2.5, 4.0))
    suite.inject("baro", Fault.dropout(5.0, 5.5))
    suite.inject("airspeed", Fault.biased(4.0, 1.0, 2.0))
    suite.inject("gps", Fault.noisy(2.0, 6.0, 7.0))
    suite.inject("gps", Fault.biased((1.0, -2.0, 0.5), 7.0, 8.0))
    return suite


@pytest.mark.parametrize("config", [SensorSuiteConfig(seed=1), odd_config()])
def test_sample_is_update_on_every_sensor(config):
    fast = with_faults(SensorSuite(config, field_ned_gauss=linear_field))
    slow = with_faults(SensorSuite(config, field_ned_gauss=linear_field))
    for k in range(2500):
        truth = moving_truth(k, 0.003)
        expected = [r for s in slow.sensors.values() if (r := s.update(truth)) is not None]
        assert fast.sample(truth) == expected


def test_time_going_back_names_the_first_sensor_and_changes_nothing():
    suite = SensorSuite(SensorSuiteConfig(seed=3, accelerometer=None))
    suite.sample(moving_truth(10))
    with pytest.raises(ValueError, match=r"^gyroscope: time went back from 0.04 s to 0.0 s"):
        suite.sample(moving_truth(0))
    twin = SensorSuite(SensorSuiteConfig(seed=3, accelerometer=None))
    twin.sample(moving_truth(10))
    assert suite.sample(moving_truth(11)) == twin.sample(moving_truth(11))
    empty = SensorSuite(SensorSuiteConfig(**{name: None for name in SENSOR_NAMES}))
    assert empty.sample(moving_truth(10)) == empty.sample(moving_truth(0)) == []  # no one refuses


# Digests of the readings of these two suites, recorded with the sensors as they were
# before the fast paths (sitl-bridge 318d218). They change only if numpy's normals
# (PCG64, ziggurat) or the error models change: then look at why before updating them.
DEFAULT_DIGEST = "be9d7a3b8dec5c12f77acc5001e0d71c848ab53ca1b0f02d1ed8ba01d5b36c50"
ODD_DIGEST = "6165fbf347c91d4584e0d6e67714981c2df60a32c947a45e329b20e95d6f46e8"


def test_a_seeded_suite_gives_the_recorded_readings_to_the_bit():
    suite = with_faults(SensorSuite(SensorSuiteConfig(seed=2026), field_ned_gauss=linear_field))
    assert digest([r for k in range(2500) for r in suite.sample(moving_truth(k))]) == (
        DEFAULT_DIGEST
    )
    odd = SensorSuite(odd_config(), field_ned_gauss=linear_field)
    odd.inject("gyro", Fault.noisy(0.5, 1.0, 2.0))
    odd.inject("gps", Fault.stuck(2.0, 2.6))
    assert digest([r for k in range(2500) for r in odd.sample(moving_truth(k, 0.003))]) == (
        ODD_DIGEST
    )
