"""The built-in autopilot's energy controller: altitude and airspeed -> pitch and throttle.

The Total Energy Control System (A. A. Lambregts, "Vertical flight path and speed
control autopilot design using total energy principles", AIAA 83-2239, 1983; the form
of ArduPilot's AP_TECS): the total specific energy rate g h' + V V' is controlled by
the throttle, the energy balance rate g h' - V V' by the pitch. Its memory is an
explicit, immutable state (``TecsState``); its integrators have the anti-windup of
sitl.autopilot.control.limits. The vertical speed is -v_down of the ``Estimate``.

The law is a kernel on the params as one array (``P``, from ``law_params``).
``tecs_step`` calls it on an ``Estimate``; ``tecs_attitude_step`` calls it and then
the inner loops (sitl.autopilot.control.attitude) on its pitch and throttle, in one
kernel.
"""

import math
from typing import NamedTuple

import numpy as np

from sitl import frozen
from sitl.autopilot.control.attitude import (
    MIN_CONTROL_AIRSPEED_MPS,
    AttitudeState,
    attitude_law,
    turn_terms,
)
from sitl.autopilot.control.law_params import (
    P_HEIGHT_TC,
    P_MAX_ACCEL,
    P_MAX_AIRSPEED,
    P_MAX_CLIMB,
    P_MAX_SINK,
    P_MIN_AIRSPEED,
    P_PITCH_DAMPING,
    P_PITCH_MAX,
    P_PITCH_MIN,
    P_SPEED_FILTER,
    P_SPEED_TC,
    P_SPEED_WEIGHT,
    P_TECS_PITCH_KI,
    P_THROTTLE_FF,
    P_THROTTLE_KI,
    P_THROTTLE_KP,
    P_THROTTLE_MAX,
    P_THROTTLE_MIN,
    P_TRIM_THROTTLE,
    P_TURN_THROTTLE_FF,
    law_params,
)
from sitl.autopilot.control.limits import integrate
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.params import AutopilotParams
from sitl.compile.jit import kernel
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.limits import clip
from sitl.model.state import Controls

_controls = frozen.constructor(Controls)  # (aileron, elevator, rudder, throttle), brake 0
_new_tuple = tuple.__new__  # a named tuple from a tuple of its fields (as its _make does)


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
    ``tecs_law``'s.
    """
    _, _, turn, _ = turn_terms(estimate)
    throttle_integrator, pitch_integrator, v_f, v_rate = state
    airspeed = estimate.airspeed_mps
    started = pitch_integrator is not None
    out, new_state = tecs_law(
        law_params(params),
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


def tecs_attitude_step(
    alt_cmd_m: float,
    airspeed_cmd_mps: float,
    alt_m: float,
    bank_cmd_rad: float,
    estimate: Estimate,
    tecs_state: TecsState,
    attitude_state: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> tuple[TecsOutput, TecsState, Controls, AttitudeState]:
    """``tecs_step``, then ``attitude_step`` on its pitch and throttle, in one kernel call."""
    _, _, roll, pitch, _, rates, _, _, _, _, _, velocity, airspeed, _, _ = estimate
    cos_bank, tan_bank, turn, cos_pitch = turn_terms(estimate)
    throttle_integrator, pitch_integrator, v_f, v_rate = tecs_state
    started = pitch_integrator is not None
    tecs, state, surfaces, attitude = tecs_attitude_law(
        law_params(params),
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


# --- the laws (kernels; P: the law_params array)
@kernel
def tecs_law(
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
    w = P[P_SPEED_FILTER]
    residual = airspeed - v_f
    v_f += (v_rate + 2.0 * w * residual) * dt_s
    v_rate += w * w * residual * dt_s
    speed = clip(v_f, MIN_CONTROL_AIRSPEED_MPS, math.inf)
    climb_dem = clip((alt_cmd_m - alt_m) / P[P_HEIGHT_TC], -P[P_MAX_SINK], P[P_MAX_CLIMB])
    min_airspeed = P[P_MIN_AIRSPEED]
    speed_cmd = clip(airspeed_cmd_mps, min_airspeed, P[P_MAX_AIRSPEED])
    max_accel = P[P_MAX_ACCEL]
    accel_dem = clip((speed_cmd - v_f) / P[P_SPEED_TC], -max_accel, max_accel)
    spe_rate_dem, ske_rate_dem = g * climb_dem, speed * accel_dem
    spe_rate, ske_rate = g * climb_rate, speed * v_rate
    # throttle: total energy rate
    ste_rate_dem = spe_rate_dem + ske_rate_dem
    ste_rate_error = ste_rate_dem - (spe_rate + ske_rate)
    low, high = P[P_THROTTLE_MIN], P[P_THROTTLE_MAX]
    underspeed = airspeed < min_airspeed
    if underspeed:
        raw_throttle = high
    else:
        raw_throttle = (
            P[P_TRIM_THROTTLE]
            + P[P_THROTTLE_FF] * ste_rate_dem
            + P[P_THROTTLE_KP] * ste_rate_error
            + throttle_integrator
            + P[P_TURN_THROTTLE_FF] * turn
        )
    throttle = clip(raw_throttle, low, high)
    increment = P[P_THROTTLE_KI] * ste_rate_error * dt_s
    throttle_integrator = integrate(throttle_integrator, increment, raw_throttle, low, high, 1.0)
    # pitch: energy balance rate (speed weight 2: speed only)
    weight = 2.0 if underspeed else P[P_SPEED_WEIGHT]
    seb_rate_dem = spe_rate_dem * (2.0 - weight) - ske_rate_dem * weight
    seb_rate = spe_rate * (2.0 - weight) - ske_rate * weight
    seb_rate_error = seb_rate_dem - seb_rate
    gain = 1.0 / (g * speed)
    if not pitch_integrator_started:
        pitch_integrator = pitch - gain * seb_rate_dem
    raw_pitch = pitch_integrator + gain * (seb_rate_dem + P[P_PITCH_DAMPING] * seb_rate_error)
    low, high = P[P_PITCH_MIN], P[P_PITCH_MAX]
    pitch_cmd = clip(raw_pitch, low, high)
    increment = P[P_TECS_PITCH_KI] * gain * seb_rate_error * dt_s
    pitch_integrator = integrate(pitch_integrator, increment, raw_pitch, low, high, high - low)
    return (
        (pitch_cmd, throttle, climb_dem, accel_dem, ste_rate_error, seb_rate_error),
        (throttle_integrator, pitch_integrator, v_f, v_rate),
    )


@kernel
def tecs_attitude_law(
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
    """``tecs_law``, then ``attitude_law`` on its pitch and throttle."""
    tecs, state = tecs_law(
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
    surfaces, attitude = attitude_law(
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
