"""The in-process loop's fused fast paths give the bits of the readable steps they replace.

sitl.autopilot.control.laws.tecs_attitude_step (one kernel for tecs_step then
attitude_step), control._controls (a Controls built without the frozen dataclass's
__init__), the log row's _truth_angles (quaternion_to_euler and wrap_pi in one
call) and the estimator's fused handler kernels (_airspeeds, _correct_baro,
_correct_gps, _gps_gravity, _air_data_step, _air_velocity), each against the
calls it stands for, on seeded random inputs that reach the limits and saturations.
Equality is to the bit (float.hex), not within a tolerance. The flights themselves
(same seed, same log to the bit) are checked by
tests/sitl/autopilot/flight/test_flight_rates.py and the golden tlog
(tests/bridge/recording/test_replay.py).
"""

import math
import pickle
import random
from dataclasses import astuple

import numpy as np
import pytest

from sitl import frames
from sitl.autopilot.control import laws as control
from sitl.autopilot.control.laws import AttitudeState, TecsState
from sitl.autopilot.estimator import estimator
from sitl.autopilot.estimator.estimator import Estimate
from sitl.autopilot.flight.loop import _truth_angles
from sitl.autopilot.params import C172_PARAMS
from sitl.environment import atmosphere
from sitl.model.state import Controls

SEED = 3
N_CASES = 3000  # per test: a second or so each


def bits(values) -> list[str]:
    """Every float of a (nested) tuple as its hex: equal lists are equal bits."""
    out = []
    for v in values:
        if isinstance(v, tuple):
            out.extend(bits(v))
        elif v is None or isinstance(v, bool):
            out.append(repr(v))
        else:
            out.append(float(v).hex())
    return out


def random_quaternion(rng: random.Random) -> tuple[float, float, float, float]:
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    if rng.random() < 0.1:  # near the vertical: pitch close to +-90 deg
        q = [1.0, 0.0, rng.choice((1.0, -1.0)) * (1.0 + rng.gauss(0.0, 1e-9)), 0.0]
    size = math.sqrt(sum(x * x for x in q))
    return tuple(x / size for x in q)  # type: ignore[return-value]


def test_truth_angles_are_quaternion_to_euler_and_wrap_pi_to_the_bit():
    rng = random.Random(SEED)
    for _ in range(N_CASES):
        q = random_quaternion(rng)
        heading_est = rng.uniform(-4.0, 4.0)
        roll, pitch, heading = frames.quaternion_to_euler(*q)
        expected = (roll, pitch, heading, frames.wrap_pi(heading_est - heading))
        assert bits(_truth_angles(*q, heading_est)) == bits(expected)


def test_controls_built_directly_equal_the_dataclass():
    built, made = control._controls(0.1, -0.2, 0.3, 0.4), Controls(0.1, -0.2, 0.3, 0.4)
    assert built == made and hash(built) == hash(made) and repr(built) == repr(made)
    assert astuple(built) == astuple(made) == (0.1, -0.2, 0.3, 0.4, 0.0)
    assert pickle.loads(pickle.dumps(built)) == made
    assert built.float32() == made.float32()
    with pytest.raises(AttributeError):  # still frozen
        built.aileron = 1.0  # type: ignore[misc]


def random_estimate(rng: random.Random) -> Estimate:
    roll = rng.uniform(-1.6, 1.6)  # beyond the compensated band now and then
    pitch = rng.uniform(-0.6, 0.6)
    heading = rng.uniform(-math.pi, math.pi)
    airspeed = rng.choice((rng.uniform(0.0, 80.0), rng.uniform(25.0, 60.0)))
    return Estimate(
        time_s=rng.uniform(0.0, 100.0),
        quaternion=frames.euler_to_quaternion(roll, pitch, heading),
        roll_rad=roll,
        pitch_rad=pitch,
        heading_rad=heading,
        rates_body_radps=tuple(rng.uniform(-1.0, 1.0) for _ in range(3)),  # type: ignore[arg-type]
        lat_deg=35.0,
        lon_deg=-106.0,
        alt_msl_m=2000.0,
        north_m=0.0,
        east_m=0.0,
        velocity_ned_mps=(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-15, 15)),
        airspeed_mps=airspeed,
        calibrated_airspeed_mps=airspeed,
        gps_ok=True,
    )


def test_tecs_attitude_step_is_tecs_step_then_attitude_step_to_the_bit():
    rng = random.Random(SEED)
    params = C172_PARAMS
    packed = control.fused_params(params)
    for _ in range(N_CASES):
        estimate = random_estimate(rng)
        tecs_state = TecsState(
            rng.uniform(-1.2, 1.2),
            None if rng.random() < 0.2 else rng.uniform(-0.5, 0.5),
            None if rng.random() < 0.2 else rng.uniform(0.0, 70.0),
            rng.uniform(-3.0, 3.0),
        )
        attitude_state = AttitudeState(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        alt_m = rng.uniform(0.0, 500.0)
        alt_cmd = alt_m + rng.choice((0.0, rng.uniform(-300.0, 300.0)))
        speed_cmd = rng.uniform(20.0, 70.0)
        bank_cmd = rng.uniform(-1.0, 1.0)
        dt = rng.choice((0.02, 0.004, rng.uniform(0.0, 0.1)))
        tecs_out, new_tecs = control.tecs_step(
            alt_cmd, speed_cmd, alt_m, estimate, tecs_state, params, dt
        )
        controls, new_attitude = control.attitude_step(
            bank_cmd, tecs_out.pitch_rad, tecs_out.throttle, estimate, attitude_state, params, dt
        )
        fused = control.tecs_attitude_step(
            alt_cmd, speed_cmd, alt_m, bank_cmd, estimate, tecs_state, attitude_state, packed, dt
        )
        assert bits(fused[0]) == bits(tecs_out)
        assert bits(fused[1]) == bits(new_tecs)
        assert bits(astuple(fused[2])) == bits(astuple(controls))
        assert bits(fused[3]) == bits(new_attitude)
        assert type(fused[0]) is type(tecs_out) and type(fused[1]) is type(new_tecs)


def test_fused_params_follow_the_params_names():
    packed = control.fused_params(C172_PARAMS)
    assert len(packed) == len(control.FUSED_PARAMS)
    for i, name in enumerate(control.FUSED_PARAMS):
        assert packed[i] == getattr(C172_PARAMS, name)


def test_airspeed_kernel_is_the_atmosphere_functions_to_the_bit():
    rng = random.Random(SEED)
    for _ in range(N_CASES):
        dp = rng.choice((rng.uniform(-50.0, 3000.0), 0.0, -0.0))
        t, p = rng.uniform(200.0, 320.0), rng.uniform(50_000.0, 105_000.0)
        cas = atmosphere.calibrated_airspeed_mps(max(dp, 0.0))
        tas = atmosphere.true_airspeed_from_calibrated_mps(cas, t, p)
        assert bits(estimator._airspeeds(dp, True, t, p)) == bits((cas, tas))
        assert bits(estimator._airspeeds(dp, False, 0.0, 0.0)) == bits((cas, cas))


def test_baro_and_gps_correction_kernels_are_the_axis_calls_to_the_bit():
    rng = random.Random(SEED)
    k = (1.5, 0.75, 0.125)
    for _ in range(N_CASES // 3):
        start = np.array([rng.uniform(-100.0, 100.0) for _ in range(estimator.NAV_SIZE)])
        dt = rng.choice((0.02, 0.1, rng.uniform(0.0, 2.0)))
        pressure, offset = rng.uniform(50_000.0, 105_000.0), rng.uniform(-50.0, 50.0)
        fused, plain = start.copy(), start.copy()
        estimator._correct_baro(fused, pressure, offset, dt, *k)
        altitude = estimator.pressure_altitude_m(pressure) + offset
        estimator._correct_position(plain, estimator.NAV_DOWN, -altitude, dt, *k)
        assert fused.tobytes() == plain.tobytes()
        north, east, vn, ve, vd = (rng.uniform(-100.0, 100.0) for _ in range(5))
        latency, gain_dt = rng.uniform(0.0, 0.3), rng.uniform(0.0, 1.5)
        fused, plain = start.copy(), start.copy()
        estimator._correct_gps(fused, north, east, vn, ve, vd, latency, dt, gain_dt, k, k)
        estimator._correct_position(plain, estimator.NAV_NORTH, north, dt, *k)
        estimator._correct_position(plain, estimator.NAV_EAST, east, dt, *k)
        an, ae, ad = plain[estimator.NAV_ACCEL : estimator.NAV_ACCEL + 3].tolist()
        estimator._correct_velocity(plain, estimator.NAV_NORTH, vn + an * latency, gain_dt)
        estimator._correct_velocity(plain, estimator.NAV_EAST, ve + ae * latency, gain_dt)
        estimator._correct_velocity(plain, estimator.NAV_DOWN, vd + ad * latency, gain_dt)
        assert fused.tobytes() == plain.tobytes()


def test_gps_gravity_kernel_is_two_history_look_ups_and_the_difference():
    rng = random.Random(SEED)
    history = estimator._ForceHistory(64)
    rows = [(0.004 * i, *(rng.uniform(-5.0, 5.0) for _ in range(3))) for i in range(40)]
    history.rows[: len(rows)] = rows
    history.span[:] = (0, len(rows))
    for _ in range(N_CASES // 3):
        t0 = rng.uniform(-0.2, 0.2)
        t1 = t0 + rng.uniform(0.01, 0.3)
        v0 = tuple(rng.uniform(-50.0, 50.0) for _ in range(3))
        v1 = tuple(rng.uniform(-50.0, 50.0) for _ in range(3))
        s0, s1 = history.at(t0), history.at(t1)
        found, gravity = estimator._gps_gravity(history.rows, history.span, t0, t1, v0, v1)
        assert found == (s0 is not None and s1 is not None)
        if found:
            span = t1 - t0
            expected = tuple(
                ((b - a) - (y - x)) / span for a, b, x, y in zip(v0, v1, s0, s1, strict=True)
            )
            assert bits(gravity) == bits(expected)


def test_air_data_kernels_are_the_estimators_python_steps():
    rng = random.Random(SEED)
    for _ in range(N_CASES):
        q = random_quaternion(rng)
        direction = (1.0 + rng.gauss(0.0, 0.05), rng.gauss(0.0, 0.05), rng.gauss(0.0, 0.1))
        tas = rng.uniform(10.0, 70.0)
        wind = (rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0))
        velocity = tuple(rng.uniform(-60.0, 60.0) for _ in range(3))
        wind_gain, k = rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)
        # the Python of Estimator._air_velocity_ne and _learn_air_data before the kernel
        dcm = frames.quaternion_to_dcm(*q)
        d = estimator._rotate(dcm, direction)
        air_n, air_e = tas * d[0], tas * d[1]
        assert bits(estimator._air_velocity(q, direction, tas)) == bits((air_n, air_e))
        vn, ve, vd = velocity
        wn, we = wind
        new_wind = (wn + wind_gain * (vn - air_n - wn), we + wind_gain * (ve - air_e - we))
        u, v, w = estimator._rotate_back(dcm, (vn - new_wind[0], ve - new_wind[1], vd))
        du, dv, dw = direction
        new_direction = (
            du + k * (u / tas - du),
            dv + k * (v / tas - dv),
            dw + k * (w / tas - dw),
        )
        fused = estimator._air_data_step(q, direction, tas, wind, velocity, wind_gain, k)
        assert bits(fused) == bits((new_wind, new_direction))


def test_euler_wrapped_is_quaternion_to_euler_and_wrap_pi_to_the_bit():
    rng = random.Random(SEED)
    for _ in range(N_CASES):
        q = random_quaternion(rng)
        roll, pitch, heading = frames.quaternion_to_euler(*q)
        expected = (roll, pitch, frames.wrap_pi(heading))
        assert bits(estimator._euler_wrapped(*q)) == bits(expected)
