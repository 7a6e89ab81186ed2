"""The built-in autopilot's control loops: pure steps on (Estimate, targets, dt).

Inner loops (each a PID with its integrator in an explicit, immutable state: a named tuple):

- bank [rad] -> aileron, with roll-rate damping;
- pitch [rad] -> elevator, with pitch-rate damping and the load-factor
  feed-forward a turn needs (ArduPlane's PTCH2SRV_RLL);
- rudder: a yaw damper on the yaw rate beyond the coordinated-turn rate
  r = g tan(bank) cos(pitch) / V, plus an aileron feed-forward against adverse yaw.

Outer loops:

- lateral acceleration [m/s^2] (from L1 guidance) or a course error -> bank
  command, limited to the maximum bank;
- altitude and airspeed -> pitch and throttle with the Total Energy Control System
  (A. A. Lambregts, "Vertical flight path and speed control autopilot design using
  total energy principles", AIAA 83-2239, 1983; the form of ArduPilot's AP_TECS):
  the total specific energy rate g h' + V V' is controlled by the throttle, the
  energy balance rate g h' - V V' by the pitch.

Anti-windup: an integrator does not move in the direction that would push a
saturated output further, and is clipped to its own limit. Every output is clipped
to its travel. Frames: Euler angles and body rates are those of ``Estimate`` (FRD,
NED); the vertical speed is -v_down.

The steps run at the control rate, so the hot ones (``attitude_step``, ``tecs_step``)
are written flat: the clips and the anti-windup rule inlined (``x = low if x < low
else x`` is ``max(x, low)`` to the bit, NaN and signed zeros included), the states
and outputs small named tuples instead of dataclasses to ``replace``. The arithmetic
is the same expression for expression, so the results are bit for bit those of the
readable helpers ``_clip`` and ``_integrate`` (tests/test_autopilot_control.py).
The autopilot's update flies the two in one compiled call, ``tecs_attitude_step``
(their arithmetic again, expression for expression, the transcendental terms
evaluated in Python: the same bits, tests/test_loop_fast_paths.py).
"""

import math
from typing import NamedTuple

import numpy as np

from sitl.autopilot.estimator import Estimate
from sitl.autopilot.params import AutopilotParams
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.jit import kernel
from sitl.state import Controls

# Below this airspeed [m/s] the loops use it instead (1/V terms stay finite on the ground).
MIN_CONTROL_AIRSPEED_MPS = 10.0
# The load-factor and coordination terms stop growing beyond this bank [rad].
MAX_COMPENSATED_BANK_RAD = math.radians(60.0)
_MIN_COMPENSATED_BANK_RAD = -MAX_COMPENSATED_BANK_RAD
# A named tuple built from a tuple of all its fields, at half the cost of calling the class.
_new_tuple = tuple.__new__
_new_object = object.__new__
_cos, _tan = math.cos, math.tan


def _controls(aileron: float, elevator: float, rudder: float, throttle: float) -> Controls:
    """``Controls(aileron, elevator, rudder, throttle)`` (brake 0), at a third of the cost.

    The frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``;
    this fills the new instance's ``__dict__`` directly: an equal object (==, hash,
    repr, astuple, pickle), built at the control rate (tests/test_loop_fast_paths.py).
    """
    controls = _new_object(Controls)
    fields = controls.__dict__
    fields["aileron"] = aileron
    fields["elevator"] = elevator
    fields["rudder"] = rudder
    fields["throttle"] = throttle
    fields["brake"] = 0.0
    return controls


def _clip(value: float, low: float, high: float) -> float:
    return min(max(value, low), high)


def _integrate(
    integrator: float, increment: float, output: float, low: float, high: float, limit: float
) -> float:
    """Integrator after ``increment``: frozen while the output sits at a limit it would push."""
    if (output >= high and increment > 0.0) or (output <= low and increment < 0.0):
        return integrator
    return _clip(integrator + increment, -limit, limit)


class AttitudeState(NamedTuple):
    """Integrators of the inner loops (normalised surface units)."""

    roll_integrator: float = 0.0  # aileron
    pitch_integrator: float = 0.0  # elevator, on top of trim_elevator


class TecsState(NamedTuple):
    """The energy controller's memory: integrators and the airspeed-rate filter."""

    throttle_integrator: float = 0.0  # throttle, on top of trim_throttle
    pitch_integrator_rad: float | None = None  # None: not started (set from the pitch)
    airspeed_filtered_mps: float | None = None  # None: not started
    airspeed_rate_mps2: float = 0.0


class TecsOutput(NamedTuple):
    """TECS demands and its diagnostics (SI)."""

    pitch_rad: float
    throttle: float
    climb_rate_demand_mps: float
    airspeed_rate_demand_mps2: float
    total_energy_rate_error_wpkg: float  # W/kg = m^2/s^3
    balance_rate_error_wpkg: float


def _airspeed(estimate: Estimate) -> float:
    return max(estimate.airspeed_mps, MIN_CONTROL_AIRSPEED_MPS)


def _bank_for_compensation(estimate: Estimate) -> float:
    return _clip(estimate.roll_rad, -MAX_COMPENSATED_BANK_RAD, MAX_COMPENSATED_BANK_RAD)


def _roll_loop(
    bank_cmd_rad: float, estimate: Estimate, integrator: float, p: AutopilotParams, dt_s: float
) -> tuple[float, float]:
    """(aileron, new roll integrator): ``roll_step``'s arithmetic, inlined."""
    error = bank_cmd_rad - estimate.roll_rad
    raw = p.roll_kp * error + integrator - p.roll_kd * estimate.rates_body_radps[0]
    aileron = -1.0 if raw < -1.0 else raw
    aileron = 1.0 if aileron > 1.0 else aileron
    increment = p.roll_ki * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = p.roll_integrator_max
        integrator += increment
        integrator = -limit if -limit > integrator else integrator
        integrator = limit if limit < integrator else integrator
    return aileron, integrator


def _pitch_loop(
    pitch_cmd_rad: float,
    estimate: Estimate,
    bank_rad: float,
    integrator: float,
    p: AutopilotParams,
    dt_s: float,
) -> tuple[float, float]:
    """(elevator, new pitch integrator): ``pitch_step``'s arithmetic with the clipped bank."""
    error = pitch_cmd_rad - estimate.pitch_rad
    extra_load = 1.0 / math.cos(bank_rad) - 1.0
    raw = (
        p.trim_elevator
        + p.pitch_kp * error
        + integrator
        - p.pitch_kd * estimate.rates_body_radps[1]
        + p.pitch_turn_ff * extra_load
    )
    elevator = -1.0 if raw < -1.0 else raw
    elevator = 1.0 if elevator > 1.0 else elevator
    increment = p.pitch_ki * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = p.pitch_integrator_max
        integrator += increment
        integrator = -limit if -limit > integrator else integrator
        integrator = limit if limit < integrator else integrator
    return elevator, integrator


def _compensated_bank(roll_rad: float) -> float:
    """The roll [rad] clipped to the compensated band (``_bank_for_compensation``)."""
    bank = _MIN_COMPENSATED_BANK_RAD if roll_rad < _MIN_COMPENSATED_BANK_RAD else roll_rad
    return MAX_COMPENSATED_BANK_RAD if bank > MAX_COMPENSATED_BANK_RAD else bank


def roll_step(
    bank_cmd_rad: float,
    estimate: Estimate,
    state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[float, AttitudeState]:
    """Aileron [-1, 1] holding ``bank_cmd_rad`` (+ right wing down); the new state."""
    aileron, integrator = _roll_loop(bank_cmd_rad, estimate, state[0], params, dt_s)
    return aileron, AttitudeState(integrator, state[1])


def pitch_step(
    pitch_cmd_rad: float,
    estimate: Estimate,
    state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[float, AttitudeState]:
    """Elevator [-1, 1] holding ``pitch_cmd_rad`` (+ nose up); the new state."""
    bank = _compensated_bank(estimate.roll_rad)
    elevator, integrator = _pitch_loop(pitch_cmd_rad, estimate, bank, state[1], params, dt_s)
    return elevator, AttitudeState(state[0], integrator)


def coordinated_yaw_rate_radps(estimate: Estimate) -> float:
    """Body yaw rate [rad/s] of a coordinated level turn at the current bank and speed."""
    bank = _bank_for_compensation(estimate)
    return (
        STANDARD_GRAVITY_MPS2 * math.tan(bank) * math.cos(estimate.pitch_rad) / _airspeed(estimate)
    )


def _rudder(aileron: float, estimate: Estimate, bank_rad: float, p: AutopilotParams) -> float:
    """``rudder_step`` with the clipped bank given (the same arithmetic)."""
    airspeed = estimate.airspeed_mps
    airspeed = MIN_CONTROL_AIRSPEED_MPS if airspeed < MIN_CONTROL_AIRSPEED_MPS else airspeed
    coordinated = (
        STANDARD_GRAVITY_MPS2 * math.tan(bank_rad) * math.cos(estimate.pitch_rad) / airspeed
    )
    raw = (
        -p.yaw_damper_kd * (estimate.rates_body_radps[2] - coordinated)
        + p.rudder_aileron_ff * aileron
    )
    raw = -1.0 if raw < -1.0 else raw
    return 1.0 if raw > 1.0 else raw


def rudder_step(aileron: float, estimate: Estimate, params: AutopilotParams) -> float:
    """Rudder [-1, 1]: yaw damper about the coordinated rate plus adverse-yaw feed-forward."""
    return _rudder(aileron, estimate, _compensated_bank(estimate.roll_rad), params)


def bank_for_lateral_accel_rad(
    lateral_accel_mps2: float, estimate: Estimate, params: AutopilotParams
) -> float:
    """Bank [rad] for a lateral acceleration (+ to the right), within the bank limit.

    A level coordinated turn: tan(bank) = a / g, with the pitch's cos as ArduPlane's
    AP_L1_Control::nav_roll_cd does.
    """
    bank = math.atan(lateral_accel_mps2 * math.cos(estimate.pitch_rad) / STANDARD_GRAVITY_MPS2)
    limit = params.max_bank_rad
    bank = -limit if -limit > bank else bank
    return limit if limit < bank else bank


def course_to_bank_rad(
    course_cmd_rad: float,
    estimate: Estimate,
    params: AutopilotParams,
    time_constant_s: float = 5.0,
) -> float:
    """Bank [rad] turning the ground course to ``course_cmd_rad`` (from north, clockwise).

    The course rate demanded is the wrapped error over ``time_constant_s`` [s]; a turn at
    course rate w and speed V needs a lateral acceleration V w.
    """
    vn, ve, _ = estimate.velocity_ned_mps
    speed = math.hypot(vn, ve)
    course = math.atan2(ve, vn) if speed > 1.0 else estimate.heading_rad
    error = (course_cmd_rad - course + math.pi) % (2.0 * math.pi) - math.pi
    accel = max(speed, MIN_CONTROL_AIRSPEED_MPS) * error / time_constant_s
    return bank_for_lateral_accel_rad(accel, estimate, params)


def tecs_step(
    alt_cmd_m: float,
    airspeed_cmd_mps: float,
    alt_m: float,
    estimate: Estimate,
    state: TecsState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[TecsOutput, TecsState]:
    """Pitch [rad] and throttle [0, 1] for an altitude [m] and a true airspeed [m/s].

    ``alt_m`` is the current altitude in the same datum as ``alt_cmd_m``. Demands:
    h' = (h_cmd - h) / tau_h and V' = (V_cmd - V) / tau_V, each limited. Throttle from
    the total energy rate (feed-forward, proportional and integral on its error, plus
    the drag of the turn); pitch from the balance rate: its demand over g V is the
    flight path angle asked for, its error damps, and its integral finds the trim
    angle of attack. Below ``min_airspeed_mps`` the pitch looks after speed only.
    (Every clip inlined: module docstring.)
    """
    p = params
    g = STANDARD_GRAVITY_MPS2
    throttle_integrator, pitch_integrator, v_f, v_rate = state
    airspeed = estimate.airspeed_mps
    # airspeed and its rate: a second-order state-variable filter (no accelerometer here)
    w = p.tecs_speed_filter_radps
    if v_f is None:
        v_f = airspeed
    residual = airspeed - v_f
    v_f += (v_rate + 2.0 * w * residual) * dt_s
    v_rate += w * w * residual * dt_s
    speed = MIN_CONTROL_AIRSPEED_MPS if v_f < MIN_CONTROL_AIRSPEED_MPS else v_f

    climb_rate = -estimate.velocity_ned_mps[2]
    climb_dem = (alt_cmd_m - alt_m) / p.tecs_height_time_constant_s
    low = -p.tecs_max_sink_rate_mps
    climb_dem = low if low > climb_dem else climb_dem
    high = p.tecs_max_climb_rate_mps
    climb_dem = high if high < climb_dem else climb_dem
    min_airspeed = p.min_airspeed_mps
    speed_cmd = min_airspeed if min_airspeed > airspeed_cmd_mps else airspeed_cmd_mps
    high = p.max_airspeed_mps
    speed_cmd = high if high < speed_cmd else speed_cmd
    accel_dem = (speed_cmd - v_f) / p.tecs_speed_time_constant_s
    high = p.tecs_max_accel_mps2
    low = -high
    accel_dem = low if low > accel_dem else accel_dem
    accel_dem = high if high < accel_dem else accel_dem
    spe_rate_dem, ske_rate_dem = g * climb_dem, speed * accel_dem
    spe_rate, ske_rate = g * climb_rate, speed * v_rate

    # throttle: total energy rate
    ste_rate_dem = spe_rate_dem + ske_rate_dem
    ste_rate_error = ste_rate_dem - (spe_rate + ske_rate)
    roll = estimate.roll_rad  # (_compensated_bank)
    bank = _MIN_COMPENSATED_BANK_RAD if roll < _MIN_COMPENSATED_BANK_RAD else roll
    bank = MAX_COMPENSATED_BANK_RAD if bank > MAX_COMPENSATED_BANK_RAD else bank
    turn = 1.0 / math.cos(bank) ** 2 - 1.0
    low, high = p.throttle_min, p.throttle_max
    underspeed = airspeed < min_airspeed
    if underspeed:
        raw_throttle = high
    else:
        raw_throttle = (
            p.trim_throttle
            + p.tecs_throttle_ff * ste_rate_dem
            + p.tecs_throttle_kp * ste_rate_error
            + throttle_integrator
            + p.tecs_turn_throttle_ff * turn
        )
    throttle = low if low > raw_throttle else raw_throttle
    throttle = high if high < throttle else throttle
    increment = p.tecs_throttle_ki * ste_rate_error * dt_s
    if not (
        (raw_throttle >= high and increment > 0.0) or (raw_throttle <= low and increment < 0.0)
    ):
        throttle_integrator += increment
        throttle_integrator = -1.0 if throttle_integrator < -1.0 else throttle_integrator
        throttle_integrator = 1.0 if throttle_integrator > 1.0 else throttle_integrator

    # pitch: energy balance rate (speed weight 2: speed only)
    weight = 2.0 if underspeed else p.tecs_speed_weight
    seb_rate_dem = spe_rate_dem * (2.0 - weight) - ske_rate_dem * weight
    seb_rate = spe_rate * (2.0 - weight) - ske_rate * weight
    seb_rate_error = seb_rate_dem - seb_rate
    gain = 1.0 / (g * speed)
    if pitch_integrator is None:  # start from the pitch flown, less the feed-forward
        pitch_integrator = estimate.pitch_rad - gain * seb_rate_dem
    raw_pitch = pitch_integrator + gain * (seb_rate_dem + p.tecs_pitch_damping * seb_rate_error)
    low, high = p.pitch_min_rad, p.pitch_max_rad
    pitch = low if low > raw_pitch else raw_pitch
    pitch = high if high < pitch else pitch
    increment = p.tecs_pitch_ki * gain * seb_rate_error * dt_s
    if not ((raw_pitch >= high and increment > 0.0) or (raw_pitch <= low and increment < 0.0)):
        limit = high - low
        pitch_integrator += increment
        pitch_integrator = -limit if -limit > pitch_integrator else pitch_integrator
        pitch_integrator = limit if limit < pitch_integrator else pitch_integrator
    out = _new_tuple(
        TecsOutput, (pitch, throttle, climb_dem, accel_dem, ste_rate_error, seb_rate_error)
    )
    return out, _new_tuple(TecsState, (throttle_integrator, pitch_integrator, v_f, v_rate))


def attitude_step(
    bank_cmd_rad: float,
    pitch_cmd_rad: float,
    throttle: float,
    estimate: Estimate,
    state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[Controls, AttitudeState]:
    """All surfaces for a bank and pitch [rad] and a throttle [0, 1]: the inner loops.

    ``roll_step``, ``pitch_step`` and ``rudder_step`` in one flat pass (``_roll_loop``,
    ``_pitch_loop`` and ``_rudder`` inlined: the same arithmetic, the same bits).
    """
    p = params
    roll_integrator, pitch_integrator = state
    roll, pitch = estimate.roll_rad, estimate.pitch_rad
    p_radps, q_radps, r_radps = estimate.rates_body_radps
    # roll
    error = bank_cmd_rad - roll
    raw = p.roll_kp * error + roll_integrator - p.roll_kd * p_radps
    aileron = -1.0 if raw < -1.0 else raw
    aileron = 1.0 if aileron > 1.0 else aileron
    increment = p.roll_ki * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = p.roll_integrator_max
        roll_integrator += increment
        roll_integrator = -limit if -limit > roll_integrator else roll_integrator
        roll_integrator = limit if limit < roll_integrator else roll_integrator
    # pitch, with the load factor of the bank (clipped to the compensated band)
    bank = _MIN_COMPENSATED_BANK_RAD if roll < _MIN_COMPENSATED_BANK_RAD else roll
    bank = MAX_COMPENSATED_BANK_RAD if bank > MAX_COMPENSATED_BANK_RAD else bank
    error = pitch_cmd_rad - pitch
    raw = (
        p.trim_elevator
        + p.pitch_kp * error
        + pitch_integrator
        - p.pitch_kd * q_radps
        + p.pitch_turn_ff * (1.0 / math.cos(bank) - 1.0)
    )
    elevator = -1.0 if raw < -1.0 else raw
    elevator = 1.0 if elevator > 1.0 else elevator
    increment = p.pitch_ki * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = p.pitch_integrator_max
        pitch_integrator += increment
        pitch_integrator = -limit if -limit > pitch_integrator else pitch_integrator
        pitch_integrator = limit if limit < pitch_integrator else pitch_integrator
    # rudder: yaw damper about the coordinated rate, adverse-yaw feed-forward
    airspeed = estimate.airspeed_mps
    airspeed = MIN_CONTROL_AIRSPEED_MPS if airspeed < MIN_CONTROL_AIRSPEED_MPS else airspeed
    coordinated = STANDARD_GRAVITY_MPS2 * math.tan(bank) * math.cos(pitch) / airspeed
    rudder = -p.yaw_damper_kd * (r_radps - coordinated) + p.rudder_aileron_ff * aileron
    rudder = -1.0 if rudder < -1.0 else rudder
    rudder = 1.0 if rudder > 1.0 else rudder
    low, high = p.throttle_min, p.throttle_max
    throttle = low if low > throttle else throttle
    controls = _controls(aileron, elevator, rudder, high if high < throttle else throttle)
    return controls, _new_tuple(AttitudeState, (roll_integrator, pitch_integrator))


# The params ``tecs_attitude_step`` reads, in the order of its array (``fused_params``).
FUSED_PARAMS = (
    "tecs_speed_filter_radps",
    "tecs_height_time_constant_s",
    "tecs_max_sink_rate_mps",
    "tecs_max_climb_rate_mps",
    "min_airspeed_mps",
    "max_airspeed_mps",
    "tecs_speed_time_constant_s",
    "tecs_max_accel_mps2",
    "throttle_min",
    "throttle_max",
    "trim_throttle",
    "tecs_throttle_ff",
    "tecs_throttle_kp",
    "tecs_turn_throttle_ff",
    "tecs_throttle_ki",
    "tecs_speed_weight",
    "tecs_pitch_damping",
    "pitch_min_rad",
    "pitch_max_rad",
    "tecs_pitch_ki",
    "roll_kp",
    "roll_kd",
    "roll_ki",
    "roll_integrator_max",
    "trim_elevator",
    "pitch_kp",
    "pitch_kd",
    "pitch_turn_ff",
    "pitch_ki",
    "pitch_integrator_max",
    "yaw_damper_kd",
    "rudder_aileron_ff",
)
(
    _P_SPEED_FILTER,
    _P_HEIGHT_TC,
    _P_MAX_SINK,
    _P_MAX_CLIMB,
    _P_MIN_AIRSPEED,
    _P_MAX_AIRSPEED,
    _P_SPEED_TC,
    _P_MAX_ACCEL,
    _P_THROTTLE_MIN,
    _P_THROTTLE_MAX,
    _P_TRIM_THROTTLE,
    _P_THROTTLE_FF,
    _P_THROTTLE_KP,
    _P_TURN_THROTTLE_FF,
    _P_THROTTLE_KI,
    _P_SPEED_WEIGHT,
    _P_PITCH_DAMPING,
    _P_PITCH_MIN,
    _P_PITCH_MAX,
    _P_TECS_PITCH_KI,
    _P_ROLL_KP,
    _P_ROLL_KD,
    _P_ROLL_KI,
    _P_ROLL_INTEGRATOR_MAX,
    _P_TRIM_ELEVATOR,
    _P_PITCH_KP,
    _P_PITCH_KD,
    _P_PITCH_TURN_FF,
    _P_PITCH_KI,
    _P_PITCH_INTEGRATOR_MAX,
    _P_YAW_DAMPER_KD,
    _P_RUDDER_AILERON_FF,
) = range(len(FUSED_PARAMS))


def fused_params(params: AutopilotParams) -> np.ndarray:
    """The params ``tecs_attitude_step`` reads (FUSED_PARAMS), as one float array."""
    return np.array([float(getattr(params, name)) for name in FUSED_PARAMS])


def tecs_attitude_step(
    alt_cmd_m: float,
    airspeed_cmd_mps: float,
    alt_m: float,
    bank_cmd_rad: float,
    estimate: Estimate,
    tecs_state: TecsState,
    attitude_state: AttitudeState,
    packed_params: np.ndarray,
    dt_s: float,
) -> tuple[TecsOutput, TecsState, Controls, AttitudeState]:
    """``tecs_step`` then ``attitude_step`` on its pitch and throttle, in one kernel call.

    ``packed_params``: ``fused_params`` of the params. The same bits as the two
    Python steps (tests/test_loop_fast_paths.py): the kernel does their additions,
    products, quotients and comparisons in their order, and the transcendental
    terms (the cos, tan and the square of the compensated bank, the cos of the
    pitch) are evaluated here in Python, as the steps do, and passed in.
    """
    _, _, roll, pitch, _, rates, _, _, _, _, _, velocity, airspeed, _, _ = estimate
    bank = _MIN_COMPENSATED_BANK_RAD if roll < _MIN_COMPENSATED_BANK_RAD else roll
    bank = MAX_COMPENSATED_BANK_RAD if bank > MAX_COMPENSATED_BANK_RAD else bank
    cos_bank = _cos(bank)
    turn = 1.0 / cos_bank**2 - 1.0  # (CPython's pow: not always x * x to the bit)
    throttle_integrator, pitch_integrator, v_f, v_rate = tecs_state
    started = pitch_integrator is not None
    tecs, state, surfaces, attitude = _tecs_attitude_kernel(
        packed_params,
        alt_cmd_m,
        airspeed_cmd_mps,
        alt_m,
        bank_cmd_rad,
        airspeed,
        -velocity[2],
        roll,
        pitch,
        rates,
        throttle_integrator,
        pitch_integrator if started else 0.0,
        started,
        airspeed if v_f is None else v_f,
        v_rate,
        attitude_state[0],
        attitude_state[1],
        turn,
        cos_bank,
        _tan(bank),
        _cos(pitch),
        dt_s,
    )
    aileron, elevator, rudder, throttle = surfaces
    return (
        _new_tuple(TecsOutput, tecs),
        _new_tuple(TecsState, state),
        _controls(aileron, elevator, rudder, throttle),
        _new_tuple(AttitudeState, attitude),
    )


@kernel
def _tecs_attitude_kernel(
    P: np.ndarray,
    alt_cmd_m: float,
    airspeed_cmd_mps: float,
    alt_m: float,
    bank_cmd_rad: float,
    airspeed: float,
    climb_rate: float,
    roll: float,
    pitch: float,
    rates: tuple[float, float, float],
    throttle_integrator: float,
    pitch_integrator: float,
    pitch_integrator_started: bool,
    v_f: float,
    v_rate: float,
    roll_integrator: float,
    elevator_integrator: float,
    turn: float,
    cos_bank: float,
    tan_bank: float,
    cos_pitch: float,
    dt_s: float,
) -> tuple[
    tuple[float, float, float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float],
]:
    """``tecs_step`` and ``attitude_step``'s arithmetic, expression for expression.

    ``rates``: the body rates p, q, r [rad/s]. Returns the TecsOutput's six fields,
    the TecsState's four, the aileron, elevator, rudder and throttle, and the
    AttitudeState's two.
    """
    g = STANDARD_GRAVITY_MPS2
    p_radps, q_radps, r_radps = rates
    # --- tecs_step
    w = P[_P_SPEED_FILTER]
    residual = airspeed - v_f
    v_f += (v_rate + 2.0 * w * residual) * dt_s
    v_rate += w * w * residual * dt_s
    speed = MIN_CONTROL_AIRSPEED_MPS if v_f < MIN_CONTROL_AIRSPEED_MPS else v_f
    climb_dem = (alt_cmd_m - alt_m) / P[_P_HEIGHT_TC]
    low = -P[_P_MAX_SINK]
    climb_dem = low if low > climb_dem else climb_dem
    high = P[_P_MAX_CLIMB]
    climb_dem = high if high < climb_dem else climb_dem
    min_airspeed = P[_P_MIN_AIRSPEED]
    speed_cmd = min_airspeed if min_airspeed > airspeed_cmd_mps else airspeed_cmd_mps
    high = P[_P_MAX_AIRSPEED]
    speed_cmd = high if high < speed_cmd else speed_cmd
    accel_dem = (speed_cmd - v_f) / P[_P_SPEED_TC]
    high = P[_P_MAX_ACCEL]
    low = -high
    accel_dem = low if low > accel_dem else accel_dem
    accel_dem = high if high < accel_dem else accel_dem
    spe_rate_dem, ske_rate_dem = g * climb_dem, speed * accel_dem
    spe_rate, ske_rate = g * climb_rate, speed * v_rate
    ste_rate_dem = spe_rate_dem + ske_rate_dem
    ste_rate_error = ste_rate_dem - (spe_rate + ske_rate)
    low, high = P[_P_THROTTLE_MIN], P[_P_THROTTLE_MAX]
    underspeed = airspeed < min_airspeed
    if underspeed:
        raw_throttle = high
    else:
        raw_throttle = (
            P[_P_TRIM_THROTTLE]
            + P[_P_THROTTLE_FF] * ste_rate_dem
            + P[_P_THROTTLE_KP] * ste_rate_error
            + throttle_integrator
            + P[_P_TURN_THROTTLE_FF] * turn
        )
    throttle = low if low > raw_throttle else raw_throttle
    throttle = high if high < throttle else throttle
    increment = P[_P_THROTTLE_KI] * ste_rate_error * dt_s
    if not (
        (raw_throttle >= high and increment > 0.0) or (raw_throttle <= low and increment < 0.0)
    ):
        throttle_integrator += increment
        throttle_integrator = -1.0 if throttle_integrator < -1.0 else throttle_integrator
        throttle_integrator = 1.0 if throttle_integrator > 1.0 else throttle_integrator
    weight = 2.0 if underspeed else P[_P_SPEED_WEIGHT]
    seb_rate_dem = spe_rate_dem * (2.0 - weight) - ske_rate_dem * weight
    seb_rate = spe_rate * (2.0 - weight) - ske_rate * weight
    seb_rate_error = seb_rate_dem - seb_rate
    gain = 1.0 / (g * speed)
    if not pitch_integrator_started:
        pitch_integrator = pitch - gain * seb_rate_dem
    raw_pitch = pitch_integrator + gain * (seb_rate_dem + P[_P_PITCH_DAMPING] * seb_rate_error)
    low, high = P[_P_PITCH_MIN], P[_P_PITCH_MAX]
    pitch_cmd = low if low > raw_pitch else raw_pitch
    pitch_cmd = high if high < pitch_cmd else pitch_cmd
    increment = P[_P_TECS_PITCH_KI] * gain * seb_rate_error * dt_s
    if not ((raw_pitch >= high and increment > 0.0) or (raw_pitch <= low and increment < 0.0)):
        limit = high - low
        pitch_integrator += increment
        pitch_integrator = -limit if -limit > pitch_integrator else pitch_integrator
        pitch_integrator = limit if limit < pitch_integrator else pitch_integrator
    # --- attitude_step(bank_cmd, pitch_cmd, throttle)
    error = bank_cmd_rad - roll
    raw = P[_P_ROLL_KP] * error + roll_integrator - P[_P_ROLL_KD] * p_radps
    aileron = -1.0 if raw < -1.0 else raw
    aileron = 1.0 if aileron > 1.0 else aileron
    increment = P[_P_ROLL_KI] * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = P[_P_ROLL_INTEGRATOR_MAX]
        roll_integrator += increment
        roll_integrator = -limit if -limit > roll_integrator else roll_integrator
        roll_integrator = limit if limit < roll_integrator else roll_integrator
    error = pitch_cmd - pitch
    raw = (
        P[_P_TRIM_ELEVATOR]
        + P[_P_PITCH_KP] * error
        + elevator_integrator
        - P[_P_PITCH_KD] * q_radps
        + P[_P_PITCH_TURN_FF] * (1.0 / cos_bank - 1.0)
    )
    elevator = -1.0 if raw < -1.0 else raw
    elevator = 1.0 if elevator > 1.0 else elevator
    increment = P[_P_PITCH_KI] * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = P[_P_PITCH_INTEGRATOR_MAX]
        elevator_integrator += increment
        elevator_integrator = -limit if -limit > elevator_integrator else elevator_integrator
        elevator_integrator = limit if limit < elevator_integrator else elevator_integrator
    speed = MIN_CONTROL_AIRSPEED_MPS if airspeed < MIN_CONTROL_AIRSPEED_MPS else airspeed
    coordinated = g * tan_bank * cos_pitch / speed
    rudder = -P[_P_YAW_DAMPER_KD] * (r_radps - coordinated) + P[_P_RUDDER_AILERON_FF] * aileron
    rudder = -1.0 if rudder < -1.0 else rudder
    rudder = 1.0 if rudder > 1.0 else rudder
    low, high = P[_P_THROTTLE_MIN], P[_P_THROTTLE_MAX]
    flown = low if low > throttle else throttle
    flown = high if high < flown else flown
    return (
        (pitch_cmd, throttle, climb_dem, accel_dem, ste_rate_error, seb_rate_error),
        (throttle_integrator, pitch_integrator, v_f, v_rate),
        (aileron, elevator, rudder, flown),
        (roll_integrator, elevator_integrator),
    )
