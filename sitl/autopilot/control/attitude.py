"""The built-in autopilot's inner loops and the bank for a lateral acceleration.

Each inner loop is a PID with its integrator in an explicit, immutable state
(``AttitudeState``, a named tuple):

- bank [rad] -> aileron, with roll-rate damping;
- pitch [rad] -> elevator, with pitch-rate damping and the load-factor feed-forward
  a turn needs, 1/cos(bank) - 1 (ArduPlane's PTCH2SRV_RLL);
- rudder: a yaw damper on the yaw rate beyond the coordinated-turn rate
  r = g tan(bank) cos(pitch) / V, plus an aileron feed-forward against adverse yaw.

The load-factor and coordination terms use the bank clipped to
+-MAX_COMPENSATED_BANK_RAD (``compensated_bank_rad``). Every output is clipped to its
travel; an integrator does not move in the direction that would push a saturated
output further, and is clipped to its own limit (sitl.autopilot.control.limits).
The outer loops' bank demand: a lateral acceleration [m/s^2] (from L1 guidance) or a
course error -> bank, within the maximum bank. Frames: Euler angles and body rates
are those of ``Estimate`` (FRD, NED).

The laws are kernels on the params as one array (``P``, from ``law_params``);
``roll_step``, ``pitch_step``, ``rudder_step`` and ``attitude_step`` (all three and
the throttle's clip) call them on an ``Estimate``. The cosine and tangent of the
angles are taken in Python and passed in, so a law gives the same bits compiled or
not.
"""

import math
from typing import NamedTuple

import numpy as np

from sitl import frozen
from sitl.autopilot.control.law_params import (
    P_PITCH_INTEGRATOR_MAX,
    P_PITCH_KD,
    P_PITCH_KI,
    P_PITCH_KP,
    P_PITCH_TURN_FF,
    P_ROLL_INTEGRATOR_MAX,
    P_ROLL_KD,
    P_ROLL_KI,
    P_ROLL_KP,
    P_RUDDER_AILERON_FF,
    P_THROTTLE_MAX,
    P_THROTTLE_MIN,
    P_TRIM_ELEVATOR,
    P_YAW_DAMPER_KD,
    law_params,
)
from sitl.autopilot.control.limits import integrate
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.params import AutopilotParams
from sitl.compile.jit import kernel
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.limits import clip
from sitl.model.state import Controls

# Below this airspeed [m/s] the loops use it instead (1/V terms stay finite on the ground).
MIN_CONTROL_AIRSPEED_MPS = 10.0
# The load-factor and coordination terms stop growing beyond this bank [rad].
MAX_COMPENSATED_BANK_RAD = math.radians(60.0)

_controls = frozen.constructor(Controls)  # (aileron, elevator, rudder, throttle), brake 0
_new_tuple = tuple.__new__  # a named tuple from a tuple of its fields (as its _make does)
_cos, _tan = math.cos, math.tan


class AttitudeState(NamedTuple):
    """Integrators of the inner loops (normalised surface units)."""

    roll_integrator: float = 0.0  # aileron
    pitch_integrator: float = 0.0  # elevator, on top of trim_elevator


def compensated_bank_rad(roll_rad: float) -> float:
    """The roll [rad] within +-MAX_COMPENSATED_BANK_RAD: the bank of the turn terms."""
    return clip(roll_rad, -MAX_COMPENSATED_BANK_RAD, MAX_COMPENSATED_BANK_RAD)


def turn_terms(estimate: Estimate) -> tuple[float, float, float, float]:
    """(cos, tan of the compensated bank, 1/cos^2 of it - 1, cos of the pitch).

    1/cos^2(bank) - 1 is the turn's extra load (the TECS throttle feed-forward's).
    """
    bank = compensated_bank_rad(estimate.roll_rad)
    cos_bank = _cos(bank)
    turn = 1.0 / cos_bank**2 - 1.0  # (CPython's pow: not always x * x to the bit)
    return cos_bank, _tan(bank), turn, _cos(estimate.pitch_rad)


def roll_step(
    bank_cmd_rad: float,
    estimate: Estimate,
    state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[float, AttitudeState]:
    """Aileron [-1, 1] holding ``bank_cmd_rad`` (+ right wing down); the new state."""
    aileron, integrator = roll_law(
        law_params(params),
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
    elevator, integrator = pitch_law(
        law_params(params),
        pitch_cmd_rad,
        estimate.pitch_rad,
        estimate.rates_body_radps[1],
        _cos(compensated_bank_rad(estimate.roll_rad)),
        state[1],
        dt_s,
    )
    return elevator, AttitudeState(state[0], integrator)


def rudder_step(aileron: float, estimate: Estimate, params: AutopilotParams) -> float:
    """Rudder [-1, 1]: yaw damper about the coordinated rate plus adverse-yaw feed-forward."""
    return rudder_law(
        law_params(params),
        aileron,
        estimate.rates_body_radps[2],
        estimate.airspeed_mps,
        _tan(compensated_bank_rad(estimate.roll_rad)),
        _cos(estimate.pitch_rad),
    )


def attitude_step(
    bank_cmd_rad: float,
    pitch_cmd_rad: float,
    throttle: float,
    estimate: Estimate,
    state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[Controls, AttitudeState]:
    """All surfaces for a bank and pitch [rad], and the throttle [0, 1] clipped; the new state.

    ``roll_step``, ``pitch_step`` and ``rudder_step`` in one call (``attitude_law``).
    """
    cos_bank, tan_bank, _, cos_pitch = turn_terms(estimate)
    surfaces, new_state = attitude_law(
        law_params(params),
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


def bank_for_lateral_accel_rad(
    lateral_accel_mps2: float, estimate: Estimate, params: AutopilotParams
) -> float:
    """Bank [rad] for a lateral acceleration (+ to the right), within the bank limit.

    A level coordinated turn: tan(bank) = a / g, with the pitch's cos as ArduPlane's
    AP_L1_Control::nav_roll_cd does.
    """
    bank = math.atan(lateral_accel_mps2 * math.cos(estimate.pitch_rad) / STANDARD_GRAVITY_MPS2)
    return clip(bank, -params.max_bank_rad, params.max_bank_rad)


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


# --- the laws (kernels; P: the law_params array)
@kernel
def roll_law(
    P: np.ndarray, bank_cmd: float, roll: float, p_radps: float, integrator: float, dt_s: float
) -> tuple[float, float]:
    """(aileron [-1, 1], roll integrator): bank error PI, roll-rate damping, anti-windup."""
    error = bank_cmd - roll
    raw = P[P_ROLL_KP] * error + integrator - P[P_ROLL_KD] * p_radps
    increment = P[P_ROLL_KI] * error * dt_s
    integrator = integrate(integrator, increment, raw, -1.0, 1.0, P[P_ROLL_INTEGRATOR_MAX])
    return clip(raw, -1.0, 1.0), integrator


@kernel
def pitch_law(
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
        P[P_TRIM_ELEVATOR]
        + P[P_PITCH_KP] * error
        + integrator
        - P[P_PITCH_KD] * q_radps
        + P[P_PITCH_TURN_FF] * (1.0 / cos_bank - 1.0)
    )
    increment = P[P_PITCH_KI] * error * dt_s
    integrator = integrate(integrator, increment, raw, -1.0, 1.0, P[P_PITCH_INTEGRATOR_MAX])
    return clip(raw, -1.0, 1.0), integrator


@kernel
def coordinated_yaw_rate_radps(tan_bank: float, cos_pitch: float, airspeed_mps: float) -> float:
    """Body yaw rate [rad/s] of a coordinated level turn: g tan(bank) cos(pitch) / V.

    V is the airspeed [m/s], not below MIN_CONTROL_AIRSPEED_MPS.
    """
    speed = clip(airspeed_mps, MIN_CONTROL_AIRSPEED_MPS, math.inf)
    return STANDARD_GRAVITY_MPS2 * tan_bank * cos_pitch / speed


@kernel
def rudder_law(
    P: np.ndarray,
    aileron: float,
    r_radps: float,
    airspeed: float,
    tan_bank: float,
    cos_pitch: float,
) -> float:
    """Rudder [-1, 1]: yaw damper about the coordinated yaw rate, aileron feed-forward."""
    coordinated = coordinated_yaw_rate_radps(tan_bank, cos_pitch, airspeed)
    rudder = -P[P_YAW_DAMPER_KD] * (r_radps - coordinated) + P[P_RUDDER_AILERON_FF] * aileron
    return clip(rudder, -1.0, 1.0)


@kernel
def attitude_law(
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
    aileron, roll_integrator = roll_law(P, bank_cmd, roll, p_radps, roll_integrator, dt_s)
    elevator, pitch_integrator = pitch_law(
        P, pitch_cmd, pitch, q_radps, cos_bank, pitch_integrator, dt_s
    )
    rudder = rudder_law(P, aileron, r_radps, airspeed, tan_bank, cos_pitch)
    flown = clip(throttle, P[P_THROTTLE_MIN], P[P_THROTTLE_MAX])
    return (aileron, elevator, rudder, flown), (roll_integrator, pitch_integrator)
