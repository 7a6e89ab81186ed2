"""The autopilot's loops have the right signs, limits and anti-windup."""

import math
from dataclasses import replace

import numpy as np
import pytest

from sitl.autopilot.control import laws as control
from sitl.autopilot.control.laws import AttitudeState, TecsState
from sitl.autopilot.estimator.estimator import Estimate
from sitl.autopilot.params import BOOK_C172_PARAMS, C172_PARAMS, AutopilotParams, params_for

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
    r_turn = control.coordinated_yaw_rate_radps(estimate(roll_rad=bank))
    assert r_turn == pytest.approx(9.80665 * math.tan(bank) * math.cos(0.06) / 50.0)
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
    return control.tecs_step(alt_cmd, speed_cmd, e.alt_msl_m, e, TecsState(), P, DT)[0]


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
        out, state = control.tecs_step(2000.0, 50.0, 2000.0, e, state, P, DT)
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


# --- the flat (inlined) steps against the readable helpers, bit for bit


def same_bits(a: float, b: float) -> bool:
    """Equal as IEEE doubles: the same value and sign of zero, or both NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def reference_attitude(bank_cmd, pitch_cmd, throttle, e, state, p, dt):
    """attitude_step written with _clip and _integrate (the loops' readable form)."""
    clip, integrate = control._clip, control._integrate
    error = bank_cmd - e.roll_rad
    raw = p.roll_kp * error + state.roll_integrator - p.roll_kd * e.rates_body_radps[0]
    aileron = clip(raw, -1.0, 1.0)
    roll_i = integrate(
        state.roll_integrator, p.roll_ki * error * dt, raw, -1.0, 1.0, p.roll_integrator_max
    )
    bank = control._bank_for_compensation(e)
    error = pitch_cmd - e.pitch_rad
    raw = (
        p.trim_elevator
        + p.pitch_kp * error
        + state.pitch_integrator
        - p.pitch_kd * e.rates_body_radps[1]
        + p.pitch_turn_ff * (1.0 / math.cos(bank) - 1.0)
    )
    elevator = clip(raw, -1.0, 1.0)
    pitch_i = integrate(
        state.pitch_integrator, p.pitch_ki * error * dt, raw, -1.0, 1.0, p.pitch_integrator_max
    )
    r_error = e.rates_body_radps[2] - control.coordinated_yaw_rate_radps(e)
    rudder = clip(-p.yaw_damper_kd * r_error + p.rudder_aileron_ff * aileron, -1.0, 1.0)
    surfaces = (aileron, elevator, rudder, clip(throttle, p.throttle_min, p.throttle_max))
    return surfaces, (roll_i, pitch_i)


def reference_tecs(alt_cmd, speed_cmd, alt, e, state, p, dt):
    """tecs_step written with _clip and _integrate: (outputs, new state)."""
    clip, integrate, g = control._clip, control._integrate, control.STANDARD_GRAVITY_MPS2
    airspeed, w = e.airspeed_mps, p.tecs_speed_filter_radps
    v_f = airspeed if state.airspeed_filtered_mps is None else state.airspeed_filtered_mps
    v_rate = state.airspeed_rate_mps2
    residual = airspeed - v_f
    v_f += (v_rate + 2.0 * w * residual) * dt
    v_rate += w * w * residual * dt
    speed = max(v_f, control.MIN_CONTROL_AIRSPEED_MPS)
    climb_dem = clip(
        (alt_cmd - alt) / p.tecs_height_time_constant_s,
        -p.tecs_max_sink_rate_mps,
        p.tecs_max_climb_rate_mps,
    )
    speed_cmd = clip(speed_cmd, p.min_airspeed_mps, p.max_airspeed_mps)
    accel_dem = clip(
        (speed_cmd - v_f) / p.tecs_speed_time_constant_s,
        -p.tecs_max_accel_mps2,
        p.tecs_max_accel_mps2,
    )
    spe_dem, ske_dem = g * climb_dem, speed * accel_dem
    spe, ske = g * -e.velocity_ned_mps[2], speed * v_rate
    ste_dem = spe_dem + ske_dem
    ste_error = ste_dem - (spe + ske)
    turn = 1.0 / math.cos(control._bank_for_compensation(e)) ** 2 - 1.0
    raw = (
        p.trim_throttle
        + p.tecs_throttle_ff * ste_dem
        + p.tecs_throttle_kp * ste_error
        + state.throttle_integrator
        + p.tecs_turn_throttle_ff * turn
    )
    under = airspeed < p.min_airspeed_mps
    if under:
        raw = p.throttle_max
    throttle = clip(raw, p.throttle_min, p.throttle_max)
    throttle_i = integrate(
        state.throttle_integrator,
        p.tecs_throttle_ki * ste_error * dt,
        raw,
        p.throttle_min,
        p.throttle_max,
        1.0,
    )
    weight = 2.0 if under else p.tecs_speed_weight
    seb_dem = spe_dem * (2.0 - weight) - ske_dem * weight
    seb_error = seb_dem - (spe * (2.0 - weight) - ske * weight)
    gain = 1.0 / (g * speed)
    pitch_i = state.pitch_integrator_rad
    if pitch_i is None:
        pitch_i = e.pitch_rad - gain * seb_dem
    raw = pitch_i + gain * (seb_dem + p.tecs_pitch_damping * seb_error)
    pitch = clip(raw, p.pitch_min_rad, p.pitch_max_rad)
    pitch_i = integrate(
        pitch_i,
        p.tecs_pitch_ki * gain * seb_error * dt,
        raw,
        p.pitch_min_rad,
        p.pitch_max_rad,
        p.pitch_max_rad - p.pitch_min_rad,
    )
    out = (pitch, throttle, climb_dem, accel_dem, ste_error, seb_error)
    return out, (throttle_i, pitch_i, v_f, v_rate)


def random_cases(n=400, seed=11):
    """Estimates, commands and states over and beyond every limit, some NaN and -0.0."""
    rng = np.random.default_rng(seed)
    special = (math.nan, -0.0, 0.0, math.radians(60.0), -math.radians(60.0), 1.0, -1.0)
    for k in range(n):
        pick = lambda scale: (  # noqa: E731
            special[rng.integers(len(special))] if rng.random() < 0.1 else rng.normal(0.0, scale)
        )
        e = estimate(
            roll_rad=pick(1.0),
            pitch_rad=pick(0.3),
            rates_body_radps=(pick(0.5), pick(0.5), pick(0.5)),
            velocity_ned_mps=(50.0, 0.0, pick(5.0)),
            airspeed_mps=abs(pick(30.0)) + (0.0 if k % 7 == 0 else 20.0),
        )
        attitude = AttitudeState(pick(0.3), pick(0.3))
        tecs_state = (
            TecsState()
            if k % 5 == 0
            else TecsState(pick(0.5), pick(0.3), 40.0 + pick(10.0), pick(1.0))
        )
        yield e, (pick(1.0), pick(0.5), 0.5 + pick(1.0)), attitude, tecs_state, pick(100.0)


def test_attitude_and_tecs_steps_are_their_readable_forms_bit_for_bit():
    for e, (bank, pitch, throttle), attitude, tecs_state, alt_error in random_cases():
        controls, new_attitude = control.attitude_step(bank, pitch, throttle, e, attitude, P, DT)
        surfaces, integrators = reference_attitude(bank, pitch, throttle, e, attitude, P, DT)
        got = (controls.aileron, controls.elevator, controls.rudder, controls.throttle)
        assert all(map(same_bits, got, surfaces)), (e, bank, pitch, attitude)
        assert all(map(same_bits, new_attitude, integrators))
        # the single loops: the same bits as the combined step
        aileron, roll_state = control.roll_step(bank, e, attitude, P, DT)
        elevator, pitch_state = control.pitch_step(pitch, e, attitude, P, DT)
        assert same_bits(aileron, surfaces[0]) and same_bits(elevator, surfaces[1])
        assert same_bits(roll_state.roll_integrator, integrators[0])
        assert same_bits(pitch_state.pitch_integrator, integrators[1])
        assert same_bits(control.rudder_step(aileron, e, P), surfaces[2])
        out, new_state = control.tecs_step(
            2000.0 + alt_error, 50.0 + bank * 20.0, 2000.0, e, tecs_state, P, DT
        )
        want_out, want_state = reference_tecs(
            2000.0 + alt_error, 50.0 + bank * 20.0, 2000.0, e, tecs_state, P, DT
        )
        assert all(map(same_bits, out, want_out)), (e, tecs_state)
        assert all(map(same_bits, new_state, want_state))
