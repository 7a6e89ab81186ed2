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

The laws are written once, as compiled kernels (``_roll_law``, ``_pitch_law``,
``_rudder_law``, ``_attitude_law``, ``_tecs_law``) on the params packed in one array
(``packed_params``); ``roll_step``, ``pitch_step``, ``rudder_step``, ``attitude_step``,
``tecs_step`` and the autopilot's ``tecs_attitude_step`` (both loops in one call) are
their Python faces. The clips and the anti-windup rule are inlined (``x = low if x <
low else x`` is ``max(x, low)`` to the bit, NaN and signed zeros included) and the
transcendental terms are evaluated in Python and passed in, so the results are bit for
bit those of the readable helpers ``_clip`` and ``_integrate``
(tests/test_autopilot_control.py) whichever way the kernels run.
"""

import math
from typing import Any, NamedTuple

import numpy as np

from sitl.autopilot.estimator import Estimate
from sitl.autopilot.params import AutopilotParams
from sitl.compile.jit import kernel
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.model.state import Controls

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
    aileron, integrator = _roll_law(
        packed_params(params),
        bank_cmd_rad,
        estimate.roll_rad,
        estimate.rates_body_radps[0],
        state[0],
        dt_s,
    )
    return aileron, AttitudeState(integrator, state[1])


def pitch_step(
    pitch_cmd_rad: float,
    estimate: Estimate,
    state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[float, AttitudeState]:
    """Elevator [-1, 1] holding ``pitch_cmd_rad`` (+ nose up); the new state."""
    elevator, integrator = _pitch_law(
        packed_params(params),
        pitch_cmd_rad,
        estimate.pitch_rad,
        estimate.rates_body_radps[1],
        _cos(_compensated_bank(estimate.roll_rad)),
        state[1],
        dt_s,
    )
    return elevator, AttitudeState(state[0], integrator)


def coordinated_yaw_rate_radps(estimate: Estimate) -> float:
    """Body yaw rate [rad/s] of a coordinated level turn at the current bank and speed."""
    bank = _bank_for_compensation(estimate)
    return (
        STANDARD_GRAVITY_MPS2 * math.tan(bank) * math.cos(estimate.pitch_rad) / _airspeed(estimate)
    )


def rudder_step(aileron: float, estimate: Estimate, params: AutopilotParams) -> float:
    """Rudder [-1, 1]: yaw damper about the coordinated rate plus adverse-yaw feed-forward."""
    bank = _compensated_bank(estimate.roll_rad)
    return _rudder_law(
        packed_params(params),
        aileron,
        estimate.rates_body_radps[2],
        estimate.airspeed_mps,
        _tan(bank),
        _cos(estimate.pitch_rad),
    )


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


# The params the control laws read, in the order of their array (``packed_params``).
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
    """The params the control laws read (FUSED_PARAMS), as one float array."""
    return np.array([float(getattr(params, name)) for name in FUSED_PARAMS])


_packed: list[Any] = [None, None]  # (the params last packed, their array): one entry


def packed_params(params: AutopilotParams) -> np.ndarray:
    """``fused_params(params)``, packed again only when ``params`` is another object."""
    if _packed[0] is not params:
        _packed[1] = fused_params(params)
        _packed[0] = params
    packed: np.ndarray = _packed[1]
    return packed


def _turn_terms(estimate: Estimate) -> tuple[float, float, float, float]:
    """(cos, tan of the compensated bank, the turn's extra energy term, cos of the pitch).

    Evaluated in Python for every mode alike: the kernels take them as numbers.
    """
    bank = _compensated_bank(estimate.roll_rad)
    cos_bank = _cos(bank)
    turn = 1.0 / cos_bank**2 - 1.0  # (CPython's pow: not always x * x to the bit)
    return cos_bank, _tan(bank), turn, _cos(estimate.pitch_rad)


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

    ``alt_m`` is the current altitude in the same datum as ``alt_cmd_m``; the law is
    ``_tecs_law``'s.
    """
    _, _, turn, _ = _turn_terms(estimate)
    throttle_integrator, pitch_integrator, v_f, v_rate = state
    airspeed = estimate.airspeed_mps
    started = pitch_integrator is not None
    out, new_state = _tecs_law(
        packed_params(params),
        alt_cmd_m,
        airspeed_cmd_mps,
        alt_m,
        airspeed,
        -estimate.velocity_ned_mps[2],
        estimate.pitch_rad,
        throttle_integrator,
        0.0 if pitch_integrator is None else pitch_integrator,
        started,
        airspeed if v_f is None else v_f,
        v_rate,
        turn,
        dt_s,
    )
    return _new_tuple(TecsOutput, out), _new_tuple(TecsState, new_state)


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

    ``roll_step``, ``pitch_step`` and ``rudder_step`` in one kernel call
    (``_attitude_law``).
    """
    cos_bank, tan_bank, _, cos_pitch = _turn_terms(estimate)
    surfaces, new_state = _attitude_law(
        packed_params(params),
        bank_cmd_rad,
        pitch_cmd_rad,
        throttle,
        estimate.roll_rad,
        estimate.pitch_rad,
        estimate.rates_body_radps,
        estimate.airspeed_mps,
        state[0],
        state[1],
        cos_bank,
        tan_bank,
        cos_pitch,
        dt_s,
    )
    return _controls(*surfaces), _new_tuple(AttitudeState, new_state)


def tecs_attitude_step(
    alt_cmd_m: float,
    airspeed_cmd_mps: float,
    alt_m: float,
    bank_cmd_rad: float,
    estimate: Estimate,
    tecs_state: TecsState,
    attitude_state: AttitudeState,
    packed: np.ndarray,
    dt_s: float,
) -> tuple[TecsOutput, TecsState, Controls, AttitudeState]:
    """``tecs_step`` then ``attitude_step`` on its pitch and throttle, in one kernel call.

    ``packed``: ``packed_params`` (or ``fused_params``) of the params.
    """
    _, _, roll, pitch, _, rates, _, _, _, _, _, velocity, airspeed, _, _ = estimate
    cos_bank, tan_bank, turn, cos_pitch = _turn_terms(estimate)
    throttle_integrator, pitch_integrator, v_f, v_rate = tecs_state
    started = pitch_integrator is not None
    tecs, state, surfaces, attitude = _tecs_attitude_law(
        packed,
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
        0.0 if pitch_integrator is None else pitch_integrator,
        started,
        airspeed if v_f is None else v_f,
        v_rate,
        attitude_state[0],
        attitude_state[1],
        turn,
        cos_bank,
        tan_bank,
        cos_pitch,
        dt_s,
    )
    return (
        _new_tuple(TecsOutput, tecs),
        _new_tuple(TecsState, state),
        _controls(*surfaces),
        _new_tuple(AttitudeState, attitude),
    )


# --- the laws (compiled; P: packed_params)
@kernel
def _roll_law(
    P: np.ndarray, bank_cmd: float, roll: float, p_radps: float, integrator: float, dt_s: float
) -> tuple[float, float]:
    """(aileron [-1, 1], roll integrator): bank error PI, roll-rate damping, anti-windup."""
    error = bank_cmd - roll
    raw = P[_P_ROLL_KP] * error + integrator - P[_P_ROLL_KD] * p_radps
    aileron = -1.0 if raw < -1.0 else raw
    aileron = 1.0 if aileron > 1.0 else aileron
    increment = P[_P_ROLL_KI] * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = P[_P_ROLL_INTEGRATOR_MAX]
        integrator += increment
        integrator = -limit if -limit > integrator else integrator
        integrator = limit if limit < integrator else integrator
    return aileron, integrator


@kernel
def _pitch_law(
    P: np.ndarray,
    pitch_cmd: float,
    pitch: float,
    q_radps: float,
    cos_bank: float,
    integrator: float,
    dt_s: float,
) -> tuple[float, float]:
    """(elevator [-1, 1], pitch integrator): pitch error PI on trim, q damping.

    Plus the turn's load-factor feed-forward, 1/cos(bank) - 1 (the compensated bank).
    """
    error = pitch_cmd - pitch
    raw = (
        P[_P_TRIM_ELEVATOR]
        + P[_P_PITCH_KP] * error
        + integrator
        - P[_P_PITCH_KD] * q_radps
        + P[_P_PITCH_TURN_FF] * (1.0 / cos_bank - 1.0)
    )
    elevator = -1.0 if raw < -1.0 else raw
    elevator = 1.0 if elevator > 1.0 else elevator
    increment = P[_P_PITCH_KI] * error * dt_s
    if not ((raw >= 1.0 and increment > 0.0) or (raw <= -1.0 and increment < 0.0)):
        limit = P[_P_PITCH_INTEGRATOR_MAX]
        integrator += increment
        integrator = -limit if -limit > integrator else integrator
        integrator = limit if limit < integrator else integrator
    return elevator, integrator


@kernel
def _rudder_law(
    P: np.ndarray,
    aileron: float,
    r_radps: float,
    airspeed: float,
    tan_bank: float,
    cos_pitch: float,
) -> float:
    """Rudder [-1, 1]: yaw damper about r = g tan(bank) cos(pitch) / V, aileron feed-forward."""
    speed = MIN_CONTROL_AIRSPEED_MPS if airspeed < MIN_CONTROL_AIRSPEED_MPS else airspeed
    coordinated = STANDARD_GRAVITY_MPS2 * tan_bank * cos_pitch / speed
    rudder = -P[_P_YAW_DAMPER_KD] * (r_radps - coordinated) + P[_P_RUDDER_AILERON_FF] * aileron
    rudder = -1.0 if rudder < -1.0 else rudder
    return 1.0 if rudder > 1.0 else rudder


@kernel
def _attitude_law(
    P: np.ndarray,
    bank_cmd: float,
    pitch_cmd: float,
    throttle: float,
    roll: float,
    pitch: float,
    rates: tuple[float, float, float],
    airspeed: float,
    roll_integrator: float,
    pitch_integrator: float,
    cos_bank: float,
    tan_bank: float,
    cos_pitch: float,
    dt_s: float,
) -> tuple[tuple[float, float, float, float], tuple[float, float]]:
    """((aileron, elevator, rudder, throttle clipped), (roll, pitch integrators))."""
    p_radps, q_radps, r_radps = rates
    aileron, roll_integrator = _roll_law(P, bank_cmd, roll, p_radps, roll_integrator, dt_s)
    elevator, pitch_integrator = _pitch_law(
        P, pitch_cmd, pitch, q_radps, cos_bank, pitch_integrator, dt_s
    )
    rudder = _rudder_law(P, aileron, r_radps, airspeed, tan_bank, cos_pitch)
    low, high = P[_P_THROTTLE_MIN], P[_P_THROTTLE_MAX]
    flown = low if low > throttle else throttle
    flown = high if high < flown else flown
    return (aileron, elevator, rudder, flown), (roll_integrator, pitch_integrator)


@kernel
def _tecs_law(
    P: np.ndarray,
    alt_cmd_m: float,
    airspeed_cmd_mps: float,
    alt_m: float,
    airspeed: float,
    climb_rate: float,
    pitch: float,
    throttle_integrator: float,
    pitch_integrator: float,
    pitch_integrator_started: bool,
    v_f: float,
    v_rate: float,
    turn: float,
    dt_s: float,
) -> tuple[tuple[float, float, float, float, float, float], tuple[float, float, float, float]]:
    """TECS: (TecsOutput's six fields, TecsState's four).

    Demands h' = (h_cmd - h) / tau_h and V' = (V_cmd - V) / tau_V, each limited, on a
    second-order filter of the airspeed (its rate without an accelerometer).
    Throttle from the total energy rate (feed-forward, proportional and integral on
    its error, plus the drag of the turn, ``turn`` = 1/cos^2(bank) - 1); pitch from
    the balance rate: its demand over g V is the flight path angle asked for, its
    error damps, and its integral (started from the pitch flown less the
    feed-forward) finds the trim angle of attack. Below the minimum airspeed the
    pitch looks after speed only (speed weight 2) and the throttle is full.
    """
    g = STANDARD_GRAVITY_MPS2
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
    # throttle: total energy rate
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
    # pitch: energy balance rate (speed weight 2: speed only)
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
    return (
        (pitch_cmd, throttle, climb_dem, accel_dem, ste_rate_error, seb_rate_error),
        (throttle_integrator, pitch_integrator, v_f, v_rate),
    )


@kernel
def _tecs_attitude_law(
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
    """``_tecs_law``, then ``_attitude_law`` on its pitch and throttle."""
    tecs, state = _tecs_law(
        P,
        alt_cmd_m,
        airspeed_cmd_mps,
        alt_m,
        airspeed,
        climb_rate,
        pitch,
        throttle_integrator,
        pitch_integrator,
        pitch_integrator_started,
        v_f,
        v_rate,
        turn,
        dt_s,
    )
    surfaces, attitude = _attitude_law(
        P,
        bank_cmd_rad,
        tecs[0],
        tecs[1],
        roll,
        pitch,
        rates,
        airspeed,
        roll_integrator,
        elevator_integrator,
        cos_bank,
        tan_bank,
        cos_pitch,
        dt_s,
    )
    return tecs, state, surfaces, attitude
