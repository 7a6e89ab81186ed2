"""The autopilot's loops have the right signs, numbers, limits and anti-windup.

sitl.autopilot.control: the anti-windup integrator (limits), the inner loops
(attitude), TECS (tecs) and the params array the laws read (law_params).
"""

import math
import random
from dataclasses import astuple, replace

import pytest

from sitl.autopilot.control import attitude as control
from sitl.autopilot.control import tecs as energy
from sitl.autopilot.control.attitude import AttitudeState
from sitl.autopilot.control.law_params import LAW_PARAMS, law_params
from sitl.autopilot.control.limits import integrate
from sitl.autopilot.control.tecs import TecsState
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.params import BOOK_C172_PARAMS, C172_PARAMS, AutopilotParams, params_for
from sitl.constants import STANDARD_GRAVITY_MPS2

P = C172_PARAMS
DT = 0.004


def estimate(**overrides) -> Estimate:
    """A level, straight estimate at 50 m/s heading north (fields by name)."""
    values = {
        "time_s": 0.0,
        "quaternion": (1.0, 0.0, 0.0, 0.0),
        "roll_rad": 0.0,
        "pitch_rad": 0.06,
        "heading_rad": 0.0,
        "rates_body_radps": (0.0, 0.0, 0.0),
        "lat_deg": 35.0,
        "lon_deg": -106.0,
        "alt_msl_m": 2000.0,
        "north_m": 0.0,
        "east_m": 0.0,
        "velocity_ned_mps": (50.0, 0.0, 0.0),
        "airspeed_mps": 50.0,
        "calibrated_airspeed_mps": 45.0,
        "gps_ok": True,
    }
    values.update(overrides)
    return Estimate(**{name: values[name] for name in Estimate._fields})


def test_roll_loop_signs_and_damping():
    right, _ = control.roll_step(0.3, estimate(), AttitudeState(), P, DT)
    assert right > 0.0  # + aileron rolls right
    damped, _ = control.roll_step(
        0.0, estimate(rates_body_radps=(0.5, 0.0, 0.0)), AttitudeState(), P, DT
    )
    assert damped < 0.0


def test_pitch_loop_signs_damping_and_turn_feed_forward():
    up, _ = control.pitch_step(0.2, estimate(), AttitudeState(), P, DT)
    level, _ = control.pitch_step(0.06, estimate(), AttitudeState(), P, DT)
    assert up > level == pytest.approx(P.trim_elevator)
    pitching_up, _ = control.pitch_step(
        0.06, estimate(rates_body_radps=(0.0, 0.3, 0.0)), AttitudeState(), P, DT
    )
    assert pitching_up < level
    banked, _ = control.pitch_step(
        0.06, estimate(roll_rad=math.radians(45.0)), AttitudeState(), P, DT
    )
    assert banked - level == pytest.approx(P.pitch_turn_ff * (math.sqrt(2.0) - 1.0))


def test_integrators_clip_and_do_not_wind_up_at_a_saturated_output():
    state, level = AttitudeState(), estimate()
    for _ in range(100_000):  # 400 s of a huge bank error: the aileron saturates at once
        aileron, state = control.roll_step(3.0, level, state, P, DT)
    assert aileron == 1.0
    assert state.roll_integrator == 0.0  # frozen: the output sat at its limit throughout
    state, integral_only, level = AttitudeState(), replace(P, roll_kp=0.0), estimate()
    for _ in range(100_000):  # a small error that never saturates: clipped at its limit
        _, state = control.roll_step(0.05, level, state, integral_only, DT)
    assert state.roll_integrator == pytest.approx(P.roll_integrator_max)


def test_rudder_coordinates_a_turn_and_damps_yaw():
    bank = math.radians(30.0)
    r_turn = control.coordinated_yaw_rate_radps(math.tan(bank), math.cos(0.06), 50.0)
    assert r_turn == pytest.approx(9.80665 * math.tan(bank) * math.cos(0.06) / 50.0)
    slow = control.coordinated_yaw_rate_radps(math.tan(bank), 1.0, 2.0)  # on the ground
    assert slow == pytest.approx(9.80665 * math.tan(bank) / control.MIN_CONTROL_AIRSPEED_MPS)
    # banked right but not yet yawing: rudder right (nose right) to help the turn
    assert control.rudder_step(0.0, estimate(roll_rad=bank), P) > 0.0
    # yawing right, wings level: rudder left
    assert control.rudder_step(0.0, estimate(rates_body_radps=(0.0, 0.0, 0.2)), P) < 0.0
    # at the coordinated rate: only the adverse-yaw feed-forward
    coordinated = estimate(roll_rad=bank, rates_body_radps=(0.0, 0.0, r_turn))
    assert control.rudder_step(0.2, coordinated, P) == pytest.approx(0.2 * P.rudder_aileron_ff)


def test_lateral_acceleration_and_course_to_bank_within_the_limit():
    a = 9.80665 * math.tan(math.radians(20.0)) / math.cos(0.06)
    assert control.bank_for_lateral_accel_rad(a, estimate(), P) == pytest.approx(math.radians(20))
    assert control.bank_for_lateral_accel_rad(100.0, estimate(), P) == P.max_bank_rad
    assert control.bank_for_lateral_accel_rad(-100.0, estimate(), P) == -P.max_bank_rad
    assert control.course_to_bank_rad(math.radians(90.0), estimate(), P) > 0.0  # east: right
    assert control.course_to_bank_rad(math.radians(-30.0), estimate(), P) < 0.0


def tecs(alt_cmd=2000.0, speed_cmd=50.0, **overrides):
    e = estimate(**overrides)
    return energy.tecs_step(alt_cmd, speed_cmd, e.alt_msl_m, e, TecsState(), P, DT)[0]


def test_tecs_on_condition_holds_the_trim():
    out = tecs()
    assert out.pitch_rad == pytest.approx(0.06)
    assert out.throttle == pytest.approx(P.trim_throttle)


def test_tecs_too_low_climbs_with_more_throttle_and_nose_up():
    base, low = tecs(), tecs(alt_cmd=2050.0)
    assert low.climb_rate_demand_mps == pytest.approx(P.tecs_max_climb_rate_mps)
    assert low.throttle > base.throttle
    assert low.pitch_rad > base.pitch_rad
    high = tecs(alt_cmd=1950.0)
    assert high.throttle < base.throttle and high.pitch_rad < base.pitch_rad


def test_tecs_too_slow_adds_throttle_and_lowers_the_nose():
    base, slow = tecs(), tecs(speed_cmd=55.0)
    assert slow.throttle > base.throttle
    assert slow.pitch_rad < base.pitch_rad  # trade height for speed in the balance
    fast = tecs(speed_cmd=45.0)
    assert fast.throttle < base.throttle and fast.pitch_rad > base.pitch_rad


def test_tecs_climbing_already_asks_less_throttle_than_level_for_the_same_demand():
    level = tecs(alt_cmd=2005.0)  # 1 m/s asked
    climbing = tecs(alt_cmd=2005.0, velocity_ned_mps=(50.0, 0.0, -3.0))
    assert climbing.throttle < level.throttle
    assert climbing.pitch_rad < level.pitch_rad


def test_tecs_limits_and_underspeed_priority():
    steep = tecs(alt_cmd=3000.0, pitch_rad=0.5)
    assert steep.pitch_rad <= P.pitch_max_rad
    stalling = tecs(alt_cmd=2100.0, airspeed_mps=P.min_airspeed_mps - 5.0)
    assert stalling.throttle == P.throttle_max
    assert stalling.pitch_rad < 0.06  # speed before height


def test_tecs_integrators_remove_a_steady_energy_error():
    state = TecsState()
    e = estimate(airspeed_mps=49.0)  # 1 m/s slow and never changing
    throttles = []
    for _ in range(2500):
        out, state = energy.tecs_step(2000.0, 50.0, 2000.0, e, state, P, DT)
        throttles.append(out.throttle)
    assert throttles[-1] > throttles[100] > P.trim_throttle


def test_params_per_profile_and_validation():
    assert params_for("c172") is C172_PARAMS
    assert params_for("book-c172") is BOOK_C172_PARAMS
    assert BOOK_C172_PARAMS.cruise_airspeed_mps == 44.0  # the book's trim speed
    with pytest.raises(KeyError, match="known"):
        params_for("glider")
    with pytest.raises(ValueError, match="pitch limits"):
        replace(C172_PARAMS, pitch_min_rad=0.1)
    with pytest.raises(ValueError, match="airspeeds"):
        replace(C172_PARAMS, cruise_airspeed_mps=30.0)
    assert isinstance(C172_PARAMS, AutopilotParams)


def test_integrate_adds_clips_and_does_not_wind_up():
    assert integrate(0.1, 0.05, 0.0, -1.0, 1.0, 1.0) == pytest.approx(0.15)
    assert integrate(0.1, 0.5, 0.0, -1.0, 1.0, 0.3) == 0.3  # its own limit
    assert integrate(0.1, -0.5, 0.0, -1.0, 1.0, 0.3) == -0.3
    # the output at a limit: frozen while the increment pushes further, free back
    assert integrate(0.1, 0.05, 1.0, -1.0, 1.0, 1.0) == 0.1
    assert integrate(0.1, 0.05, 1.5, -1.0, 1.0, 1.0) == 0.1
    assert integrate(0.1, -0.05, 1.5, -1.0, 1.0, 1.0) == pytest.approx(0.05)
    assert integrate(0.1, -0.05, -1.0, -1.0, 1.0, 1.0) == 0.1
    assert integrate(0.1, 0.05, -1.0, -1.0, 1.0, 1.0) == pytest.approx(0.15)


def test_roll_and_pitch_loops_give_their_pid_numbers():
    e = estimate(rates_body_radps=(0.2, -0.1, 0.0))
    state = AttitudeState(0.01, -0.02)
    aileron, new = control.roll_step(0.1, e, state, P, DT)
    assert aileron == pytest.approx(P.roll_kp * 0.1 + 0.01 - P.roll_kd * 0.2)
    assert new == (pytest.approx(0.01 + P.roll_ki * 0.1 * DT), -0.02)
    bank = math.radians(70.0)  # beyond the compensated band: the feed-forward stops at 60 deg
    elevator, new = control.pitch_step(0.16, estimate(roll_rad=bank), state, P, DT)
    want = P.trim_elevator + P.pitch_kp * 0.1 - 0.02 + P.pitch_turn_ff * (2.0 - 1.0)
    assert elevator == pytest.approx(want)
    assert new == (0.01, pytest.approx(-0.02 + P.pitch_ki * 0.1 * DT))
    assert control.compensated_bank_rad(bank) == control.MAX_COMPENSATED_BANK_RAD
    assert control.compensated_bank_rad(-bank) == -control.MAX_COMPENSATED_BANK_RAD


def test_attitude_step_is_the_three_loops_and_the_throttle_clipped():
    rng = random.Random(5)
    for _ in range(200):
        e = estimate(
            roll_rad=rng.uniform(-1.5, 1.5),
            pitch_rad=rng.uniform(-0.5, 0.5),
            rates_body_radps=tuple(rng.uniform(-1.0, 1.0) for _ in range(3)),
            airspeed_mps=rng.uniform(0.0, 70.0),
        )
        state = AttitudeState(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3))
        bank, pitch, throttle = rng.uniform(-1, 1), rng.uniform(-0.5, 0.5), rng.uniform(-1, 2)
        controls, new = control.attitude_step(bank, pitch, throttle, e, state, P, DT)
        aileron, rolled = control.roll_step(bank, e, state, P, DT)
        elevator, pitched = control.pitch_step(pitch, e, state, P, DT)
        rudder = control.rudder_step(aileron, e, P)
        flown = min(max(throttle, P.throttle_min), P.throttle_max)
        assert astuple(controls) == (aileron, elevator, rudder, flown, 0.0)
        assert new == (rolled.roll_integrator, pitched.pitch_integrator)


def test_tecs_first_step_numbers():
    # 1 m low at the commanded speed, level: the climb demand and its energy rate
    out, state = energy.tecs_step(2001.0, 50.0, 2000.0, estimate(), TecsState(), P, DT)
    g, climb = STANDARD_GRAVITY_MPS2, 1.0 / P.tecs_height_time_constant_s
    assert out.climb_rate_demand_mps == pytest.approx(climb)
    assert out.airspeed_rate_demand_mps2 == 0.0
    assert out.total_energy_rate_error_wpkg == pytest.approx(g * climb)
    throttle = P.trim_throttle + (P.tecs_throttle_ff + P.tecs_throttle_kp) * g * climb
    assert out.throttle == pytest.approx(throttle)
    # the pitch integrator starts at the pitch less the feed-forward: what is left is
    # the damping of the balance rate error
    balance = g * climb * (2.0 - P.tecs_speed_weight)
    assert out.balance_rate_error_wpkg == pytest.approx(balance)
    assert out.pitch_rad == pytest.approx(0.06 + P.tecs_pitch_damping * balance / (g * 50.0))
    assert state.pitch_integrator_rad == pytest.approx(
        0.06 - balance / (g * 50.0) + P.tecs_pitch_ki * balance / (g * 50.0) * DT
    )
    assert state.airspeed_filtered_mps == 50.0 and state.airspeed_rate_mps2 == 0.0
    assert state.throttle_integrator == pytest.approx(P.tecs_throttle_ki * g * climb * DT)


def test_tecs_integrators_do_not_wind_up_at_the_limits():
    # far too low and too slow: the raw throttle sits above full, step after step
    state = TecsState()
    for _ in range(500):
        out, state = energy.tecs_step(9000.0, 70.0, 2000.0, estimate(), state, P, DT)
        assert out.throttle == P.throttle_max
    assert state.throttle_integrator == 0.0
    # the pitch integrator already above the pitch limit and a climb asked: it stays
    high = TecsState(0.0, P.pitch_max_rad + 0.2, 50.0, 0.0)
    out, state = energy.tecs_step(2050.0, 50.0, 2000.0, estimate(), high, P, DT)
    assert out.pitch_rad == P.pitch_max_rad
    assert out.balance_rate_error_wpkg > 0.0 and state.pitch_integrator_rad == high[1]


def test_tecs_attitude_step_is_tecs_step_then_attitude_step():
    rng = random.Random(3)
    for _ in range(200):
        e = estimate(
            roll_rad=rng.uniform(-1.5, 1.5),
            pitch_rad=rng.uniform(-0.5, 0.5),
            rates_body_radps=tuple(rng.uniform(-1.0, 1.0) for _ in range(3)),
            velocity_ned_mps=(50.0, 0.0, rng.uniform(-10.0, 10.0)),
            airspeed_mps=rng.uniform(0.0, 70.0),
        )
        tecs_state = TecsState(
            rng.uniform(-1.2, 1.2),
            None if rng.random() < 0.2 else rng.uniform(-0.5, 0.5),
            None if rng.random() < 0.2 else rng.uniform(0.0, 70.0),
            rng.uniform(-3.0, 3.0),
        )
        attitude = AttitudeState(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        alt, speed, bank = rng.uniform(0.0, 500.0), rng.uniform(20.0, 70.0), rng.uniform(-1, 1)
        alt_cmd = alt + rng.uniform(-300.0, 300.0)
        out, new_tecs = energy.tecs_step(alt_cmd, speed, alt, e, tecs_state, P, DT)
        controls, new_attitude = control.attitude_step(
            bank, out.pitch_rad, out.throttle, e, attitude, P, DT
        )
        both = energy.tecs_attitude_step(alt_cmd, speed, alt, bank, e, tecs_state, attitude, P, DT)
        assert both == (out, new_tecs, controls, new_attitude)
        assert [type(x) for x in both] == [type(x) for x in (out, new_tecs, controls, attitude)]


def test_law_params_follow_the_params_names():
    array = law_params(C172_PARAMS)
    assert len(array) == len(LAW_PARAMS)
    for i, name in enumerate(LAW_PARAMS):
        assert array[i] == getattr(C172_PARAMS, name)
    assert law_params(C172_PARAMS) is array  # the same params: the same array
    other = law_params(replace(C172_PARAMS, roll_kp=1.0))
    assert other[LAW_PARAMS.index("roll_kp")] == 1.0
