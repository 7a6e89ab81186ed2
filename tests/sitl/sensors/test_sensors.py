"""Sensor models on hand-made truth snapshots: rates, noise, latency, seeds, faults."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from sitl import frames
from sitl.constants import DEG, STANDARD_GRAVITY_MPS2, WGS84_SEMI_MAJOR_AXIS_M
from sitl.environment import atmosphere
from sitl.geodesy import ned_offset_to_geodetic
from sitl.model.truth import Truth
from sitl.sensors import (
    Accelerometer,
    AccelerometerConfig,
    AccelReading,
    AirspeedConfig,
    AirspeedReading,
    AirspeedSensor,
    Barometer,
    BarometerConfig,
    BaroReading,
    Fault,
    FaultKind,
    Gps,
    GpsConfig,
    GpsFixType,
    GpsReading,
    GyroReading,
    Gyroscope,
    GyroscopeConfig,
    Magnetometer,
    MagnetometerConfig,
    MagReading,
    NoiseChannel,
    NoiseSpec,
    SensorSuite,
    SensorSuiteConfig,
    load_sensor_config,
)
from sitl.sensors.noise import stream_seed

DT_S = 0.004  # the physics step of PX4 lockstep (250 Hz)
G = STANDARD_GRAVITY_MPS2
LAT0, LON0, ALT0 = 47.397742, 8.545594, 488.0  # PX4's default home (Zurich Irchel)


def make_truth(time_s: float = 0.0, **changes) -> Truth:
    """A truth snapshot at rest, level, heading north, ISA air at its altitude."""
    alt = changes.get("alt_msl_m", ALT0)
    temperature, pressure, density = atmosphere.isa(alt)
    base = Truth(
        time_s=time_s,
        specific_force_body_mps2=(0.0, 0.0, -G),
        angular_rate_body_radps=(0.0, 0.0, 0.0),
        quaternion=(1.0, 0.0, 0.0, 0.0),
        lat_deg=LAT0,
        lon_deg=LON0,
        alt_msl_m=alt,
        velocity_ned_mps=(0.0, 0.0, 0.0),
        static_pressure_pa=pressure,
        temperature_k=temperature,
        air_density_kgpm3=density,
        true_airspeed_mps=0.0,
        impact_pressure_pa=0.0,
        wind_ned_mps=(0.0, 0.0, 0.0),
        ground_alt_msl_m=None,
    )
    return replace(base, **changes)


def run(sensor, seconds: float, dt_s: float = DT_S, truth_at=None) -> list:
    """Readings of ``sensor`` over ``seconds`` of steps of ``dt_s``."""
    truth_at = truth_at or (lambda t: make_truth(t))
    readings = []
    for k in range(round(seconds / dt_s)):
        reading = sensor.update(truth_at(k * dt_s))
        if reading is not None:
            readings.append(reading)
    return readings


def vectors(readings, attribute: str) -> np.ndarray:
    return np.array([getattr(r, attribute) for r in readings])


# --- rates -------------------------------------------------------------------


def test_each_sensor_samples_at_its_own_rate_on_simulated_time():
    suite = SensorSuite()
    counts: dict[type, int] = {}
    for k in range(2500):  # 10 s of 4 ms steps
        for reading in suite.sample(make_truth(k * DT_S)):
            counts[type(reading)] = counts.get(type(reading), 0) + 1
    assert counts == {
        AccelReading: 2500,
        GyroReading: 2500,
        MagReading: 1000,
        BaroReading: 500,
        AirspeedReading: 500,
        GpsReading: 100,
    }


def test_samples_are_stamped_on_the_sensor_grid_whatever_the_physics_step():
    baro = Barometer()
    readings = run(baro, 10.0, dt_s=0.001)
    assert len(readings) == 500
    times = np.array([r.time_s for r in readings])
    assert np.allclose(times, np.arange(500) * 0.02, atol=1e-9)
    gps = Gps()
    assert len(run(gps, 10.0, dt_s=0.001)) == 100


def test_time_going_back_is_refused_and_reset_starts_the_streams_again():
    suite = SensorSuite(SensorSuiteConfig(seed=3))
    first = [suite.sample(make_truth(k * DT_S)) for k in range(100)]
    with pytest.raises(ValueError, match="time went back"):
        suite.sample(make_truth(0.0))
    suite.reset()
    again = [suite.sample(make_truth(k * DT_S)) for k in range(100)]
    assert again == first


# --- noise statistics ---------------------------------------------------------


def test_accelerometer_at_rest_reads_minus_g_down_within_noise():
    accel = Accelerometer(seed=1)
    readings = vectors(run(accel, 4.0), "specific_force_body_mps2")
    sigma_d = 0.004 * math.sqrt(250.0)  # Gazebo's 0.004 m/s^2/sqrt(Hz) at 250 Hz
    assert accel.channel.white_sigma == pytest.approx([sigma_d] * 3)
    # white noise: the std of first differences is sqrt(2) sigma_d (the bias cancels)
    measured = np.std(np.diff(readings, axis=0), axis=0) / math.sqrt(2.0)
    assert measured == pytest.approx([sigma_d] * 3, rel=0.05)
    # mean: truth plus the turn-on bias (a few hundredths of m/s^2), which wanders by
    # the bias random walk, 0.006 m/s^3/sqrt(Hz) x sqrt(4 s) = 0.012 m/s^2 in 4 s
    mean = readings.mean(axis=0)
    assert np.all(np.abs(mean - accel.channel.initial_bias - [0.0, 0.0, -G]) < 4.0 * 0.012)
    assert np.all(np.abs(mean - [0.0, 0.0, -G]) < 4.0 * 0.075)


def test_mean_and_std_follow_the_configured_bias_and_sigma():
    config = GyroscopeConfig(
        bias_radps=(0.01, -0.02, 0.03),
        turn_on_bias_sigma_radps=0.0,
        bias_random_walk_radps2_per_sqrt_hz=0.0,
    )
    gyro = Gyroscope(config, seed=2)
    readings = vectors(run(gyro, 20.0), "angular_rate_body_radps")  # 5000 samples
    sigma_d = config.noise_density_radps_per_sqrt_hz * math.sqrt(250.0)
    assert sigma_d == pytest.approx(5.366e-3, rel=1e-3)  # 0.31 deg/s per sample
    n = len(readings)
    assert np.all(np.abs(readings.mean(axis=0) - config.bias_radps) < 4.0 * sigma_d / math.sqrt(n))
    assert readings.std(axis=0) == pytest.approx([sigma_d] * 3, rel=0.05)


def test_gyro_at_rest_reads_zero_within_its_turn_on_bias():
    gyro = Gyroscope(seed=4)
    readings = vectors(run(gyro, 2.0), "angular_rate_body_radps")
    assert np.all(np.abs(readings.mean(axis=0)) < 4.0 * 0.5 * DEG)


def test_gauss_markov_bias_has_its_stationary_std():
    tau, sigma_b, dt = 0.5, 2.0, 0.01  # stationary std sigma_b sqrt(tau / 2) = 1
    spec = NoiseSpec(random_walk=sigma_b, correlation_time_s=tau, turn_on_sigma=1.0)
    channel = NoiseChannel(spec, 1, dt, stream_seed(5, "gm"))
    assert channel.stationary_bias_sigma == pytest.approx([1.0])
    samples = np.array([channel.measure((0.0,))[0] for _ in range(100_000)])
    assert samples.std() == pytest.approx(1.0, rel=0.05)
    assert abs(samples.mean()) < 0.1
    lag = round(tau / dt)  # correlation exp(-1) one time constant apart
    corr = np.corrcoef(samples[:-lag], samples[lag:])[0, 1]
    assert corr == pytest.approx(math.exp(-1.0), abs=0.05)


def test_pure_random_walk_grows_as_sigma_squared_times_time():
    spec = NoiseSpec(random_walk=0.3)  # correlation_time_s = inf
    ends = []
    for seed in range(400):
        channel = NoiseChannel(spec, 1, 0.01, stream_seed(seed, "rw"), chunk=100)
        for _ in range(100):
            value = channel.measure((0.0,))[0]
        ends.append(value)
    assert np.std(ends) == pytest.approx(0.3 * math.sqrt(1.0), rel=0.1)


def test_streams_do_not_depend_on_the_chunk_size():
    spec = NoiseSpec(white_sigma=1.0, random_walk=0.5, correlation_time_s=3.0, turn_on_sigma=2.0)
    a = NoiseChannel(spec, 3, 0.004, stream_seed(9, "x"), chunk=7)
    b = NoiseChannel(spec, 3, 0.004, stream_seed(9, "x"), chunk=256)
    assert [a.measure((0.0, 0.0, 0.0)) for _ in range(600)] == [
        b.measure((0.0, 0.0, 0.0)) for _ in range(600)
    ]


def test_quantisation_rounds_to_the_resolution():
    spec = NoiseSpec(white_sigma=0.3, quantum=0.25)
    channel = NoiseChannel(spec, 1, 0.02, stream_seed(1, "q"))
    values = np.array([channel.measure((10.0,))[0] for _ in range(2000)])
    assert np.allclose(values / 0.25, np.round(values / 0.25))
    assert values.mean() == pytest.approx(10.0, abs=0.03)


def test_noise_scale_zero_gives_the_truth():
    suite = SensorSuite(SensorSuiteConfig(noise_scale=0.0))
    truth = make_truth(0.0, impact_pressure_pa=551.0)
    by_type = {type(r): r for r in suite.sample(truth)}
    assert by_type[AccelReading].specific_force_body_mps2 == (0.0, 0.0, -G)
    assert by_type[GyroReading].angular_rate_body_radps == (0.0, 0.0, 0.0)
    assert by_type[BaroReading].pressure_pa == truth.static_pressure_pa
    assert by_type[AirspeedReading].differential_pressure_pa == 551.0
    gps = by_type[GpsReading]
    assert (gps.lat_deg, gps.lon_deg, gps.alt_msl_m) == (LAT0, LON0, ALT0)


# --- barometer and airspeed ---------------------------------------------------


@pytest.mark.parametrize("alt_m", [0.0, 488.0, 3000.0])
def test_barometer_reads_isa_at_its_altitude(alt_m):
    temperature, pressure, _ = atmosphere.isa(alt_m)
    readings = run(Barometer(seed=6), 10.0, truth_at=lambda t: make_truth(t, alt_msl_m=alt_m))
    p = np.array([r.pressure_pa for r in readings])
    assert abs(p.mean() - pressure) < 4.0 * 8.0  # within the drift's 4 sigma
    assert np.std(np.diff(p)) / math.sqrt(2.0) == pytest.approx(1.0, rel=0.1)  # 1 Pa white
    assert np.mean([r.temperature_k for r in readings]) == pytest.approx(temperature, abs=0.01)


def test_barometer_pressure_without_drift_has_configured_noise_and_bias():
    config = BarometerConfig(pressure_drift_sigma_pa=0.0, pressure_bias_pa=12.0)
    p = np.array([r.pressure_pa for r in run(Barometer(config, seed=7), 40.0)])  # 2000
    _, pressure, _ = atmosphere.isa(ALT0)
    assert abs(p.mean() - pressure - 12.0) < 4.0 / math.sqrt(p.size)
    assert p.std() == pytest.approx(1.0, rel=0.05)


def test_airspeed_reads_impact_pressure_and_goes_negative_only_by_noise():
    still = [r.differential_pressure_pa for r in run(AirspeedSensor(seed=8), 20.0)]
    assert abs(np.mean(still)) < 4.0 / math.sqrt(len(still))
    assert np.std(still) == pytest.approx(1.0, rel=0.08)
    assert min(still) > -5.0  # 5 sigma of a 1 Pa noise
    temperature, pressure, _ = atmosphere.isa(ALT0)
    qc = atmosphere.impact_pressure_pa(30.0, temperature, pressure)
    readings = run(
        AirspeedSensor(AirspeedConfig(bias_pa=0.0), seed=8),
        20.0,
        truth_at=lambda t: make_truth(t, true_airspeed_mps=30.0, impact_pressure_pa=qc),
    )
    dp = np.array([r.differential_pressure_pa for r in readings])
    assert dp.mean() == pytest.approx(qc, abs=4.0 / math.sqrt(dp.size))
    assert np.all(np.abs(dp - qc) < 5.0)


# --- GPS ------------------------------------------------------------------------


def north_east_m(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """Local offset [m] of a position from the home, small-angle."""
    north = (lat_deg - LAT0) * DEG * WGS84_SEMI_MAJOR_AXIS_M
    east = (lon_deg - LON0) * DEG * WGS84_SEMI_MAJOR_AXIS_M * math.cos(LAT0 * DEG)
    return north, east


def test_gps_reads_the_position_within_a_few_metres_with_a_3d_fix():
    for seed in range(5):
        readings = run(Gps(seed=seed), 30.0)
        for r in readings:
            north, east = north_east_m(r.lat_deg, r.lon_deg)
            assert math.hypot(north, east) < 8.0  # 1.27 m per axis: < 1e-5 beyond 8 m
            assert abs(r.alt_msl_m - ALT0) < 10.0
            assert r.fix_type == GpsFixType.FIX_3D
            assert r.satellites_visible >= 6
            assert r.eph_m < 3.0  # what EKF2 asks (EKF2_REQ_EPH)
            assert r.epv_m < 5.0  # EKF2_REQ_EPV
    assert readings[0].eph_m == pytest.approx(1.5 / math.sqrt(2.0 * math.log(2.0)), rel=1e-6)


def test_gps_position_error_spread_over_seeds_is_the_configured_sigma():
    north, east, up = [], [], []
    for seed in range(300):
        r = Gps(seed=seed).update(make_truth(0.0))
        n, e = north_east_m(r.lat_deg, r.lon_deg)
        north.append(n)
        east.append(e)
        up.append(r.alt_msl_m - ALT0)
    config = GpsConfig()
    assert np.std(north) == pytest.approx(config.horizontal_sigma_m, rel=0.12)
    assert np.std(east) == pytest.approx(config.horizontal_sigma_m, rel=0.12)
    assert np.std(up) == pytest.approx(config.vertical_sigma_m, rel=0.12)


def test_gps_velocity_noise_and_course_over_ground():
    velocity = (20.0, 20.0, -1.0)  # north-east, climbing
    readings = run(Gps(seed=11), 60.0, truth_at=lambda t: make_truth(t, velocity_ned_mps=velocity))
    v = vectors(readings, "velocity_ned_mps")
    assert v.mean(axis=0) == pytest.approx(velocity, abs=0.02)
    assert v.std(axis=0) == pytest.approx([0.05, 0.05, 0.075], rel=0.15)
    courses = np.array([r.course_over_ground_deg for r in readings])
    assert courses.mean() == pytest.approx(45.0, abs=0.1)
    at_rest = Gps(seed=11).update(make_truth(0.0))
    assert at_rest.course_over_ground_deg is None  # too slow for a course


def test_gps_reports_the_truth_of_its_latency_ago():
    speed = 20.0  # m/s north

    def moving(t: float) -> Truth:
        lat, lon, _ = ned_offset_to_geodetic(LAT0, LON0, ALT0, speed * t, 0.0, 0.0)
        return make_truth(t, lat_deg=lat, lon_deg=lon, velocity_ned_mps=(speed, 0.0, 0.0))

    gps = Gps(noise_scale=0.0)
    assert gps.latency_s == 0.12
    readings = run(gps, 5.0, truth_at=moving)
    assert readings[0].lat_deg == moving(0.0).lat_deg  # before 0.12 s: the oldest truth
    for r in readings[2:]:
        assert r.lat_deg == pytest.approx(moving(r.time_s - 0.12).lat_deg, abs=1e-12)
        north, _ = north_east_m(r.lat_deg, r.lon_deg)
        assert north == pytest.approx(speed * (r.time_s - 0.12), rel=2e-3)  # helper's radius


def test_gps_passes_ekf2_on_ground_drift_checks_at_rest():
    # EKF2 gnss_checks.cpp: position derivative and velocity, low-passed with a 10 s
    # time constant, against EKF2_REQ_HDRIFT = 0.1 m/s and EKF2_REQ_VDRIFT = 0.2 m/s.
    dt = 0.1
    coefficient = dt / 10.0
    worst_h = worst_v = worst_speed = 0.0
    for seed in range(5):
        gps = Gps(seed=seed)
        readings = [gps.update(make_truth(k * dt)) for k in range(1200)]  # 120 s
        previous = readings[0]
        deriv = np.zeros(3)
        vel = np.zeros(2)
        for r in readings[1:]:
            n1, e1 = north_east_m(r.lat_deg, r.lon_deg)
            n0, e0 = north_east_m(previous.lat_deg, previous.lon_deg)
            delta = np.array([n1 - n0, e1 - e0, previous.alt_msl_m - r.alt_msl_m])
            deriv = delta / dt * coefficient + deriv * (1.0 - coefficient)
            vel = np.array(r.velocity_ned_mps[:2]) * coefficient + vel * (1.0 - coefficient)
            worst_h = max(worst_h, math.hypot(deriv[0], deriv[1]))
            worst_v = max(worst_v, abs(deriv[2]))
            worst_speed = max(worst_speed, math.hypot(*vel))
            previous = r
    assert worst_h < 0.1
    assert worst_v < 0.2
    assert worst_speed < 0.1


# --- seeds ----------------------------------------------------------------------


def stream(suite: SensorSuite, seconds: float = 2.0) -> list:
    return [r for k in range(round(seconds / DT_S)) for r in suite.sample(make_truth(k * DT_S))]


def test_same_seed_same_streams_other_seed_other_streams():
    a = stream(SensorSuite(SensorSuiteConfig(seed=42)))
    b = stream(SensorSuite(SensorSuiteConfig(seed=42)))
    c = stream(SensorSuite(SensorSuiteConfig(seed=43)))
    assert a == b
    assert len(a) == len(c)
    assert all(x != y for x, y in zip(a, c, strict=True))


def test_adding_or_removing_a_sensor_leaves_the_others_streams_unchanged():
    full = SensorSuite(SensorSuiteConfig(seed=7))
    only_baro = SensorSuite(
        SensorSuiteConfig(
            seed=7,
            accelerometer=None,
            gyroscope=None,
            magnetometer=None,
            airspeed=None,
            gps=None,
        )
    )
    alone = Barometer(seed=7)
    baro_full = [r for r in stream(full) if isinstance(r, BaroReading)]
    baro_only = [r for r in stream(only_baro)]
    baro_alone = run(alone, 2.0)
    assert baro_full == baro_only == baro_alone
    # a second receiver of another name has its own streams and changes nothing
    gps_a = run(Gps(seed=7), 2.0)
    gps_b = run(Gps(seed=7, name="gps2"), 2.0)
    assert gps_a == run(Gps(seed=7), 2.0)
    assert gps_a[0].lat_deg != gps_b[0].lat_deg


# --- faults ---------------------------------------------------------------------


def test_gps_loss_reports_no_fix_and_recovers():
    gps = Gps(seed=1)
    gps.inject(Fault.gps_loss(start_s=2.0, end_s=4.0))
    readings = run(gps, 6.0)
    before = [r for r in readings if r.time_s < 2.0 - 1e-9]
    during = [r for r in readings if 2.0 - 1e-9 <= r.time_s < 4.0 - 1e-9]
    after = [r for r in readings if r.time_s >= 4.0 - 1e-9]
    assert len(during) == 20  # the receiver keeps talking
    assert all(r.fix_type == GpsFixType.FIX_3D and r.satellites_visible == 10 for r in before)
    assert all(r.fix_type == 0 and r.satellites_visible == 0 for r in during)
    assert all(math.isinf(r.eph_m) and math.isinf(r.epv_m) for r in during)
    assert all(r.lat_deg == before[-1].lat_deg for r in during)  # the last fix, held
    assert all(r.fix_type == GpsFixType.FIX_3D and r.eph_m < 3.0 for r in after)
    assert after[0].lat_deg != before[-1].lat_deg
    # the streams ran on: after the loss the readings are those of an unfaulted twin
    twin = [r for r in run(Gps(seed=1), 6.0) if r.time_s >= 4.0 - 1e-9]
    assert after == twin


def test_stuck_repeats_the_last_value_with_new_time_stamps_then_recovers():
    baro = Barometer(seed=2)
    baro.inject(Fault.stuck(start_s=1.0, end_s=2.0))
    readings = run(baro, 3.0)
    twin = run(Barometer(seed=2), 3.0)
    last_good = next(r for r in reversed(twin) if r.time_s < 1.0 - 1e-9)
    stuck = [r for r in readings if 1.0 - 1e-9 <= r.time_s < 2.0 - 1e-9]
    assert len(stuck) == 50
    assert {r.pressure_pa for r in stuck} == {last_good.pressure_pa}
    assert [r.time_s for r in stuck] == [r.time_s for r in twin[50:100]]
    assert readings[100:] == twin[100:]


def test_bias_fault_shifts_the_primary_measurement_by_exactly_the_bias():
    accel = Accelerometer(seed=3)
    accel.inject(Fault.biased((0.5, -0.25, 1.0), start_s=1.0, end_s=2.0))
    faulted = vectors(run(accel, 3.0), "specific_force_body_mps2")
    clean = vectors(run(Accelerometer(seed=3), 3.0), "specific_force_body_mps2")
    difference = faulted - clean
    assert np.allclose(difference[250:500], [0.5, -0.25, 1.0], atol=1e-12)
    assert np.all(difference[:250] == 0.0)
    assert np.all(difference[500:] == 0.0)


def test_gps_bias_fault_moves_the_position_north_east_down():
    gps = Gps(seed=4)
    gps.inject(Fault.biased((30.0, -20.0, 5.0)))
    shifted = run(gps, 1.0)
    clean = run(Gps(seed=4), 1.0)
    for a, b in zip(shifted, clean, strict=True):
        na, ea = north_east_m(a.lat_deg, a.lon_deg)
        nb, eb = north_east_m(b.lat_deg, b.lon_deg)
        assert na - nb == pytest.approx(30.0, abs=0.2)  # small-angle helper: 0.5 % radii
        assert ea - eb == pytest.approx(-20.0, abs=0.2)
        assert a.alt_msl_m - b.alt_msl_m == pytest.approx(-5.0, abs=1e-9)


def test_noise_multiplier_scales_the_white_noise():
    config = AccelerometerConfig(turn_on_bias_sigma_mps2=0.0, bias_random_walk_mps3_per_sqrt_hz=0.0)
    accel = Accelerometer(config, seed=5)
    accel.inject(Fault.noisy(10.0, start_s=0.0, end_s=8.0))
    readings = vectors(run(accel, 8.0), "specific_force_body_mps2")
    sigma_d = 0.004 * math.sqrt(250.0)
    assert readings.std(axis=0) == pytest.approx([10.0 * sigma_d] * 3, rel=0.05)
    assert readings.mean(axis=0) == pytest.approx([0.0, 0.0, -G], abs=4 * 10 * sigma_d / 44)


def test_gps_noise_fault_raises_the_reported_accuracy():
    gps = Gps(seed=6)
    gps.inject(Fault.noisy(20.0))
    r = gps.update(make_truth(0.0))
    slow_h = GpsConfig().slow_sigma_m[0]
    assert r.eph_m == pytest.approx(math.hypot(slow_h, 20.0 * 0.1))
    assert r.speed_accuracy_mps == pytest.approx(20.0 * 0.05)


def test_dropout_gives_no_readings_and_recovers():
    mag = Magnetometer(seed=1, field_ned_gauss=lambda *_: (0.2, 0.0, 0.4))
    mag.inject(Fault.dropout(start_s=1.0, end_s=1.5))
    readings = run(mag, 2.0)
    assert len(readings) == 150
    assert not [r for r in readings if 1.0 - 1e-9 <= r.time_s < 1.5 - 1e-9]


def test_faults_injected_through_the_suite_and_unsupported_ones_refused():
    suite = SensorSuite(SensorSuiteConfig(seed=1))
    suite.inject("gps", Fault.gps_loss(0.0, 1.0))
    assert suite["gps"].faults == (Fault(FaultKind.GPS_LOSS, 0.0, 1.0),)
    with pytest.raises(ValueError, match="does not support GPS_LOSS"):
        suite.inject("barometer", Fault.gps_loss())
    with pytest.raises(ValueError, match="1 or 3 values"):
        suite.inject("accelerometer", Fault.biased((1.0, 2.0)))
    with pytest.raises(ValueError, match="start_s < end_s"):
        Fault.stuck(2.0, 1.0)
    with pytest.raises(KeyError):
        suite.inject("sonar", Fault.stuck())
    suite.clear_faults()
    assert suite["gps"].faults == ()


def test_faults_by_short_name_and_open_ended_faults_ended_by_kind():
    # the failure injection (sitl/sim/faults.py) says accel, gyro, mag, baro and
    # injects NAME@T, then ends it with NAME-restore@T
    suite = SensorSuite(SensorSuiteConfig(seed=2))
    assert suite["baro"] is suite.barometer and suite["accel"] is suite.accelerometer
    suite.inject("gps", Fault.gps_loss(start_s=1.0))
    suite.inject("gps", Fault.biased(5.0, start_s=1.0))
    fixes = []
    for k in range(750):  # 3 s
        if k == 500:
            suite.clear_faults("gps", FaultKind.GPS_LOSS)  # gps-restore@2
        fixes += [
            r.fix_type for r in suite.sample(make_truth(k * DT_S)) if isinstance(r, GpsReading)
        ]
    assert fixes == [3] * 10 + [0] * 10 + [3] * 10
    assert [f.kind for f in suite["gps"].faults] == [FaultKind.BIAS]


def test_a_seed_sequence_seeds_as_its_entropy_and_spawn_key():
    assert run(Gps(seed=np.random.SeedSequence(12)), 1.0) == run(Gps(seed=12), 1.0)
    child = np.random.SeedSequence(12).spawn(2)[1]  # as sitl/sim/world.py hands it out
    suite = SensorSuite(SensorSuiteConfig(seed=child))
    assert stream(suite, 0.1) == stream(SensorSuite(SensorSuiteConfig(seed=child)), 0.1)
    assert run(Gps(seed=child), 1.0) != run(Gps(seed=12), 1.0)


# --- magnetometer ---------------------------------------------------------------


def level_truth(psi_rad: float, phi_rad: float = 0.0, theta_rad: float = 0.0) -> Truth:
    return make_truth(0.0, quaternion=frames.euler_to_quaternion(phi_rad, theta_rad, psi_rad))


@pytest.mark.parametrize("psi_deg", [0.0, 30.0, 90.0, 135.0, -120.0])
@pytest.mark.parametrize("declination_deg", [0.0, 10.0, -25.0])
def test_magnetic_heading_is_the_heading_minus_the_declination(psi_deg, declination_deg):
    horizontal, down = 0.21, 0.43  # G
    d = declination_deg * DEG
    field = (horizontal * math.cos(d), horizontal * math.sin(d), down)
    mag = Magnetometer(noise_scale=0.0, field_ned_gauss=lambda *_: field)
    mx, my, mz = mag.update(level_truth(psi_deg * DEG)).field_body_gauss
    heading = math.degrees(math.atan2(-my, mx))
    assert frames.wrap_pi((heading - (psi_deg - declination_deg)) * DEG) == pytest.approx(
        0.0, abs=1e-12
    )
    assert mz == pytest.approx(down, abs=1e-12)


def test_magnetometer_rotates_the_field_by_the_full_attitude():
    field = (0.2, -0.05, 0.45)
    mag = Magnetometer(noise_scale=0.0, field_ned_gauss=lambda *_: field)
    phi, theta, psi = 0.3, -0.2, 2.0
    body = mag.update(level_truth(psi, phi, theta)).field_body_gauss
    c = np.array(frames.dcm_body_to_ned(phi, theta, psi)).reshape(3, 3)
    assert body == pytest.approx(tuple(c.T @ np.array(field)), abs=1e-12)
    assert np.linalg.norm(body) == pytest.approx(np.linalg.norm(field), rel=1e-12)


def test_magnetometer_noise_is_gazebos_density_at_100_hz():
    mag = Magnetometer(seed=3, field_ned_gauss=lambda *_: (0.2, 0.0, 0.4))
    b = vectors(run(mag, 10.0), "field_body_gauss")
    sigma_d = 0.4e-3 * math.sqrt(100.0)
    assert np.std(np.diff(b, axis=0), axis=0) / math.sqrt(2.0) == pytest.approx(
        [sigma_d] * 3, rel=0.08
    )


def test_magnetometer_evaluates_the_field_once_per_cell():
    calls = []

    def field(lat, lon, alt, year):
        calls.append((lat, lon, alt, year))
        return (0.2, 0.0, 0.4)

    mag = Magnetometer(MagnetometerConfig(rate_hz=100.0), field_ned_gauss=field)
    step_deg = 100.0 / (DEG * WGS84_SEMI_MAJOR_AXIS_M)  # 100 m north per 0.01 s sample
    run(mag, 0.25, dt_s=0.01, truth_at=lambda t: make_truth(t, lat_deg=LAT0 + t * 100 * step_deg))
    assert len(calls) == 3  # 25 samples over 2.4 km: cells start at 0, 1.0 and 2.0 km
    assert calls[0][3] == pytest.approx(2026.414, abs=1e-3)  # 2026-06-01


def test_real_wmm_declination_reaches_the_magnetic_heading():
    magnetic = pytest.importorskip("sitl.environment.magnetic")
    mag = Magnetometer(noise_scale=0.0)
    declination = magnetic.declination_deg(LAT0, LON0, ALT0, mag.decimal_year)
    assert 2.0 < declination < 5.0  # Zurich, 2026: about +3.5 deg (east)
    mx, my, mz = mag.update(level_truth(30.0 * DEG)).field_body_gauss
    assert math.degrees(math.atan2(-my, mx)) == pytest.approx(30.0 - declination, abs=1e-9)
    inclination = math.degrees(math.atan2(mz, math.hypot(mx, my)))
    assert 60.0 < inclination < 66.0  # Zurich: about 63.5 deg down
    assert 0.45 < math.sqrt(mx * mx + my * my + mz * mz) < 0.50  # ~48 000 nT


# --- configuration ----------------------------------------------------------------


def test_configuration_loads_from_toml_and_json(tmp_path):
    toml = tmp_path / "sensors.toml"
    toml.write_text(
        "seed = 42\nnoise_scale = 0.5\n"
        "[gps]\nrate_hz = 5.0\nlatency_s = 0.2\n"
        "[airspeed]\nenabled = false\n"
        "[magnetometer]\ndate = 2027-01-15\nhard_iron_bias_gauss = [0.01, 0.0, -0.02]\n",
        encoding="utf-8",
    )
    config = load_sensor_config(toml)
    assert config.seed == 42
    assert config.noise_scale == 0.5
    assert config.gps.rate_hz == 5.0
    assert config.airspeed is None
    assert config.magnetometer.hard_iron_bias_gauss == (0.01, 0.0, -0.02)
    assert config.magnetometer.date.isoformat() == "2027-01-15"
    json_path = tmp_path / "sensors.json"
    json_path.write_text(
        json.dumps(
            {
                "seed": 42,
                "noise_scale": 0.5,
                "gps": {"rate_hz": 5.0, "latency_s": 0.2},
                "airspeed": {"enabled": False},
                "magnetometer": {"date": "2027-01-15", "hard_iron_bias_gauss": [0.01, 0.0, -0.02]},
            }
        ),
        encoding="utf-8",
    )
    assert load_sensor_config(json_path) == config
    suite = SensorSuite(config)
    assert "airspeed" not in suite.sensors
    assert suite.gps.rate_hz == 5.0


def test_configuration_refuses_unknown_keys():
    with pytest.raises(ValueError, match="unknown sensor configuration keys"):
        SensorSuiteConfig.from_mapping({"sonar": {}})
    with pytest.raises(ValueError, match=r"\[gps\] unknown keys: \['rate'\]"):
        SensorSuiteConfig.from_mapping({"gps": {"rate": 5.0}})
    with pytest.raises(ValueError, match="rate_hz"):
        SensorSuite(SensorSuiteConfig(barometer=BarometerConfig(rate_hz=0.0)))
