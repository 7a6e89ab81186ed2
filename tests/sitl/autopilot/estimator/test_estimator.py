"""The built-in autopilot's estimator against the truth: a c172 flown on truth at
1000 m and 50 m/s, straight then in a steady 30 deg turn, every sensor reading fed to
the estimator; a 20 s GPS loss; startup from a wrong attitude; from_truth."""

import bisect
import math

import numpy as np
import pytest

from sitl import frames
from sitl.autopilot.estimator import Estimate, Estimator, EstimatorConfig
from sitl.autopilot.estimator.air_data import airspeeds, pressure_altitude_m
from sitl.autopilot.estimator.attitude import MAHONY_ACCEL
from sitl.autopilot.estimator.estimator import _gyro_step
from sitl.autopilot.estimator.gps_gravity import ForceHistory, history_at
from sitl.autopilot.estimator.position import (
    NAV_ACCEL,
    NAV_DOWN,
    NAV_EAST,
    NAV_NORTH,
    NAV_SIZE,
    Axis,
    correct_position,
    correct_velocity,
)
from sitl.environment import atmosphere
from sitl.environment.conditions import Environment
from sitl.model.outputs import O_AIRSPEED, O_ROLL
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import AccelReading, GyroReading, MagReading
from sitl.sim.faults import ScheduledFault
from sitl.sim.simulation import SITL_DT_S
from sitl.sim.trim import trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
KAEG = {"lat_deg": 35.1452, "lon_deg": -106.7953}  # Double Eagle II, Albuquerque
TURN_START_S = 60.0
GPS_LOSS_S, GPS_RESTORE_S = 100.0, 120.0
SAMPLE_EVERY = 25  # compare at 10 Hz


class TurnPilot:
    """tests/sitl/sim/test_world.py's test pilot on truth, with a bank schedule
    [(t_s, bank_rad)]."""

    def __init__(self, schedule, trimmed: Controls) -> None:
        self.schedule, self.trimmed = schedule, trimmed
        self.rudder = 0.0

    def __call__(self, w: World) -> Controls:
        bank = [b for t, b in self.schedule if w.time_s >= t][-1]
        s, o = w.simulation.state, w.simulation.outputs()
        ball = w.simulation.truth().specific_force_body_mps2[1]
        climb = -s.velocity_ned_mps[2]
        self.rudder -= 0.2 * ball * SITL_DT_S
        load = 1.0 / math.cos(min(abs(o[O_ROLL]), 1.2)) - 1.0
        return Controls(
            aileron=2.0 * (bank - o[O_ROLL]) - 0.5 * s.p_radps,
            rudder=self.rudder - 0.05 * ball,
            elevator=self.trimmed.elevator
            + 0.02 * (1000.0 - s.alt_m)
            - 0.05 * climb
            + 0.45 * load
            - 0.5 * s.q_radps,
            throttle=min(1.0, self.trimmed.throttle + 0.05 * (50.0 - o[O_AIRSPEED])),
        )


def fly(seconds, *, faults=(), config=None, seed=3, turn_at_s=TURN_START_S):
    """Fly, feeding every reading; (estimate, truth as Estimate) pairs at 10 Hz."""
    env = Environment()
    cruise = trim(C172, env, alt_m=1000.0, airspeed_mps=50.0, **KAEG)
    world = World(WorldConfig(aircraft=C172, environment=env, start=cruise.state, seed=seed,
                              faults=tuple(ScheduledFault.parse(f) for f in faults)))  # fmt: skip
    pilot = TurnPilot([(0.0, 0.0), (turn_at_s, math.radians(30.0))], cruise.controls)
    estimator = Estimator(config)
    pairs, readings = [], []
    for i in range(round(seconds / SITL_DT_S)):
        for reading in world.step(pilot(world)):
            estimator.update(reading)
            readings.append(reading)
        if i % SAMPLE_EVERY == 0 and estimator.home is not None:
            truth = Estimate.from_truth(world.simulation.truth(), estimator.home)
            pairs.append((estimator.estimate(), truth))
    return pairs, readings


def errors(pairs, t0, t1):
    """Per-sample errors over [t0, t1): attitude [deg], heading [deg], position [m],
    airspeed [m/s] and gps_ok flags."""
    rows = []
    for e, t in pairs:
        if t0 <= t.time_s < t1:
            # attitude error: the angle of the rotation between the two quaternions
            dot = abs(float(np.dot(e.quaternion, t.quaternion)))
            attitude = math.degrees(2.0 * math.acos(min(1.0, dot)))
            heading = math.degrees(frames.wrap_pi(e.heading_rad - t.heading_rad))
            position = math.dist((e.north_m, e.east_m, e.alt_msl_m),
                                 (t.north_m, t.east_m, t.alt_msl_m))  # fmt: skip
            rows.append((attitude, heading, position, e.airspeed_mps - t.airspeed_mps, e.gps_ok))
    return np.array(rows)


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.fixture(scope="module")
def circuit():
    faults = (f"gps-loss@{GPS_LOSS_S}", f"gps-restore@{GPS_RESTORE_S}")
    pairs, _ = fly(150.0, faults=faults)
    return pairs


def test_straight_flight_meets_the_targets(circuit):
    e = errors(circuit, 5.0, TURN_START_S)
    assert rms(e[:, 0]) < 2.0  # attitude (full rotation angle) [deg RMS], measured 0.76
    assert rms(e[:, 1]) < 2.0  # true heading [deg RMS], measured 0.62
    assert rms(e[:, 2]) < 5.0  # 3D position [m RMS], measured 0.76
    assert rms(e[:, 3]) < 1.0  # true airspeed [m/s RMS], measured 0.02
    assert e[:, 4].all()


def test_a_steady_30_deg_turn_meets_the_targets(circuit):
    _, truth = circuit[-1]
    assert math.degrees(truth.roll_rad) == pytest.approx(30.0, abs=3.0)
    e = errors(circuit, TURN_START_S, GPS_LOSS_S)  # roll-in included
    assert rms(e[:, 0]) < 2.0  # measured 1.18 (max 2.2)
    assert rms(e[:, 1]) < 2.0  # measured 0.94
    assert rms(e[:, 2]) < 5.0  # measured 1.12
    assert rms(e[:, 3]) < 1.0
    assert e[:, 4].all()


def test_a_20_s_gps_loss_in_the_turn_stays_bounded_and_recovers(circuit):
    lost = errors(circuit, GPS_LOSS_S + 0.2, GPS_RESTORE_S)  # the fix's 0.12 s latency
    assert not lost[:, 4].any()  # gps_ok False throughout
    assert lost[:, 2].max() < 20.0  # dead reckoning on airspeed and heading, measured 13.2
    assert rms(lost[:, 0]) < 2.0  # the gyro and magnetometer carry the turn, measured 0.56
    back = errors(circuit, GPS_RESTORE_S + 0.5, 150.0)
    assert back[:, 4].all()
    assert rms(back[:, 2]) < 5.0  # measured 1.63 (6.2 at the first fix back)
    assert back[-50:, 2].max() < 5.0  # the last 5 s, measured 1.6
    assert rms(back[:, 0]) < 2.0  # measured 1.16


def test_startup_from_a_wrong_attitude_converges_within_12_s():
    wrong = EstimatorConfig(initial_euler_rad=(math.radians(30.0), math.radians(-10.0),
                                               math.radians(60.0)))  # fmt: skip
    pairs, readings = fly(30.0, config=wrong, turn_at_s=1e9)
    start = errors(pairs, 0.0, 0.5)
    assert start[0, 0] > 40.0  # it did start wrong
    settled = errors(pairs, 12.0, 30.0)  # 69 deg off at 0 s, 1.3 deg at 10 s
    assert settled[:, 0].max() < 2.0  # measured 0.95
    assert abs(settled[:, 1]).max() < 2.0
    # deterministic: the same readings give the same estimates, bit for bit
    again, once = Estimator(wrong), Estimator(wrong)
    for reading in readings:
        again.update(reading)
        once.update(reading)
    assert again.estimate() == once.estimate() == _replay(wrong, readings)


def _replay(config, readings):
    estimator = Estimator(config)
    for reading in readings:
        estimator.update(reading)
    return estimator.estimate()


def test_from_truth_reproduces_the_truth():
    env = Environment()
    cruise = trim(C172, env, alt_m=1000.0, airspeed_mps=50.0, heading_deg=120.0, **KAEG)
    world = World(WorldConfig(aircraft=C172, environment=env, start=cruise.state))
    for _ in range(10):
        world.step(cruise.controls)
    truth = world.simulation.truth()
    e = Estimate.from_truth(truth)
    assert e.time_s == truth.time_s and e.quaternion == truth.quaternion
    roll, pitch, _ = frames.quaternion_to_euler(*truth.quaternion)
    assert (e.roll_rad, e.pitch_rad) == (roll, pitch)
    assert math.degrees(e.heading_rad) == pytest.approx(120.0, abs=0.5)
    assert e.rates_body_radps == truth.angular_rate_body_radps
    assert (e.lat_deg, e.lon_deg, e.alt_msl_m) == (truth.lat_deg, truth.lon_deg, truth.alt_msl_m)
    assert (e.north_m, e.east_m) == (0.0, 0.0)
    assert e.velocity_ned_mps == truth.velocity_ned_mps
    assert e.airspeed_mps == truth.true_airspeed_mps
    assert e.calibrated_airspeed_mps == pytest.approx(
        atmosphere.calibrated_airspeed_mps(truth.impact_pressure_pa)
    )
    assert e.gps_ok
    # north / east from another home: 0.01 deg of latitude is ~1109 m at 35 deg N
    away = Estimate.from_truth(truth, (truth.lat_deg - 0.01, truth.lon_deg))
    assert away.north_m == pytest.approx(1109.0, rel=0.005)
    assert away.east_m == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("alt_m", [0.0, 1000.0, 5000.0, 10_000.0])
def test_pressure_altitude_inverts_isa(alt_m):
    _, pressure, _ = atmosphere.isa(alt_m)
    assert pressure_altitude_m(pressure) == pytest.approx(alt_m, abs=0.01)


def test_airspeeds_are_calibrated_then_true_in_the_barometers_air():
    cas = atmosphere.calibrated_airspeed_mps(800.0)
    assert airspeeds(800.0, True, 270.0, 80_000.0) == (
        cas,
        atmosphere.true_airspeed_from_calibrated_mps(cas, 270.0, 80_000.0),
    )
    assert airspeeds(800.0, False, 0.0, 0.0) == (cas, cas)  # no barometer yet
    assert airspeeds(-3.0, False, 0.0, 0.0) == (0.0, 0.0)  # a negative pressure reads as 0


def test_before_the_first_fix_it_levels_on_the_accelerometer_and_reports_no_gps():
    estimator = Estimator()
    roll = math.radians(20.0)
    g = 9.80665
    estimator.update(MagReading(0.0, (0.2, 0.0, 0.4)))
    # at rest, f = C^T (0, 0, -g): (0, -g sin(roll), -g cos(roll)) wings down by roll
    estimator.update(AccelReading(0.0, (0.0, -g * math.sin(roll), -g * math.cos(roll))))
    estimator.update(GyroReading(0.0, (0.0, 0.0, 0.0)))
    e = estimator.estimate()
    assert not e.gps_ok and estimator.home is None
    assert math.degrees(e.roll_rad) == pytest.approx(20.0, abs=1e-9)
    assert e.pitch_rad == pytest.approx(0.0, abs=1e-12)


def test_the_gyro_step_integrates_the_force_and_propagates_the_axes():
    """Level, no corrections: the force integral grows by f dt, the axes by a = f + g + bias."""
    nav = np.zeros(NAV_SIZE)
    nav[NAV_NORTH + 2] = 0.1  # an acceleration bias [m/s^2] on the north axis
    history = ForceHistory(rows=4)
    q, bias, gravity, dt = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 9.79, 0.004
    accel = (0.3, -0.2, -9.7)  # body = NED at the identity attitude
    for k in range(3):
        args = (q, bias, (0.0, 0.0, 0.0), accel, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), MAHONY_ACCEL,
                gravity, 0.0, np.zeros(9), dt)  # fmt: skip
        q, bias, _, euler, room = _gyro_step(*args, k * dt, nav, history.rows, history.span)
        assert q == (1.0, 0.0, 0.0, 0.0) and euler == (0.0, 0.0, 0.0)
        assert room == 4 - (k + 1)
        found, *integral = history_at(history.rows, history.span, k * dt)
        assert found and integral == pytest.approx([f * (k + 1) * dt for f in accel])
    t = 3 * dt
    for axis, a in zip((NAV_NORTH, NAV_EAST, NAV_DOWN), (0.4, -0.2, 0.09), strict=True):
        assert nav[axis] == pytest.approx(0.5 * a * t * t)
        assert nav[axis + 1] == pytest.approx(a * t)
        assert nav[NAV_ACCEL + axis // 3] == pytest.approx(a)


def test_a_growing_force_history_gives_the_same_estimates():
    """Four rows to start with: the history grows (and moves) and nothing changes."""
    _, readings = fly(12.0, seed=4, turn_at_s=6.0)
    default, small = Estimator(), Estimator()
    small._gps_gravity.history = ForceHistory(rows=4)
    for reading in readings:
        default.update(reading)
        small.update(reading)
        assert small.estimate() == default.estimate()
    assert default.estimate().gps_ok
    assert len(small._gps_gravity.history.rows) == 512  # 2 s at 250 Hz keep 501: grown 4 -> 512


def test_the_history_lookup_is_bisect_left_and_the_nearer_neighbour():
    """history_at: the row nearest a time as the deque and bisect found it."""
    history = ForceHistory(rows=16)
    times = [0.1 * k + 0.001 * (k % 3) for k in range(12)]
    history.span[:] = (3, 12)  # rows 3..11 kept
    for k, t in enumerate(times):
        history.rows[k] = (t, k, -k, 2.0 * k)
    kept = times[3:12]
    for time_s in (0.25, 0.3, 0.3015, 0.33, 0.35, 0.9, 1.15, 1.3, 0.2, 0.19):
        i = min(bisect.bisect_left(kept, time_s), len(kept) - 1)
        if i > 0 and abs(kept[i - 1] - time_s) < abs(kept[i] - time_s):
            i -= 1
        k = i + 3
        expected = (float(k), float(-k), 2.0 * k) if kept[0] <= time_s + 0.1 else None
        found, *integral = history_at(history.rows, history.span, time_s)
        assert (tuple(integral) if found else None) == expected, time_s
    history.span[:] = (5, 5)
    assert not history_at(history.rows, history.span, 0.5)[0]


def test_the_position_and_velocity_corrections_are_the_filter_equations():
    nav = np.zeros(NAV_SIZE)
    axis = Axis(nav, NAV_EAST, 2.0)
    for dt in (0.02, 0.1, 0.9):  # 0.9 s: k1 dt > 1, the capped gain
        position, velocity, bias = 3.0, -1.5, 0.01
        nav[NAV_EAST : NAV_EAST + 3] = (position, velocity, bias)
        correct_position(nav, NAV_EAST, 10.0, dt, axis.k1, axis.k2, axis.k3)
        error = 10.0 - position
        assert tuple(nav[NAV_EAST : NAV_EAST + 3]) == (
            position + min(axis.k1 * dt, 1.0) * error,
            velocity + axis.k2 * dt * error,
            bias + axis.k3 * dt * error,
        )
        before = axis.velocity
        correct_velocity(nav, NAV_EAST, 2.0, 4.0 * dt)
        assert axis.velocity == before + min(4.0 * dt, 1.0) * (2.0 - before)
    assert nav[NAV_NORTH] == nav[NAV_DOWN] == 0.0  # the other axes untouched
