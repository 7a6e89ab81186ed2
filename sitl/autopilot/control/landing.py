"""Landing (NAV_LAND): the glide slope, the flare, the touchdown and the rollout.

The runway line is the leg from the previous waypoint to the land point, continued
past it. Phases (``LandPhase``):

- APPROACH: L1 on the line; TECS on the glide path, the height above the field
  h(d) = d tan(land_glide_slope_rad) at a distance d [m] before the land point (the
  aim point; never above the altitude the approach began at), with its descent rate
  fed forward, at the approach airspeed (``land_approach_cas_mps``, as a true
  airspeed through the estimate's TAS/CAS ratio). Below twice the flare height the
  bank is limited to ``land_max_bank_rad``.
- FLARE, once the wheels are below ``land_flare_height_m``: throttle closed; the sink
  rate demanded falls in proportion to the wheel height (an exponential flare of time
  constant flare height / sink at the flare), never below ``land_flare_sink_mps``;
  the pitch follows it by a PI law, within [0, land_flare_pitch_max_rad].
- ROLLOUT, once the wheels are below ``land_touchdown_height_m``: throttle closed,
  wings level, the rudder on the runway line. For ``land_brake_delay_s`` the flare's
  pitch law goes on at the flare's final sink rate (so an estimate a little low still
  lands on the main wheels, and on the ground the law lowers the nose as the sink
  stays 0); then the elevator is neutral and the brakes ``land_brake``.
- STOPPED below ``land_stopped_speed_mps`` of ground speed: the landing is done.

Heights are above the home [m] (the field is flat at the home's altitude); the
wheels are ``gear_height_m`` below the CG. Positions are local north/east [m].
"""

import math
from dataclasses import replace
from enum import Enum
from typing import NamedTuple

from sitl.autopilot.control import guidance
from sitl.autopilot.control.attitude import (
    MIN_CONTROL_AIRSPEED_MPS,
    AttitudeState,
    attitude_step,
    bank_for_lateral_accel_rad,
    roll_step,
)
from sitl.autopilot.control.guidance import GuidanceOutput, Vector2
from sitl.autopilot.control.takeoff import LINE_LENGTH_M, RunwayLine, ground_steering_rudder
from sitl.autopilot.control.tecs import TecsOutput, TecsState, tecs_step
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import NavPosition
from sitl.autopilot.params import AutopilotParams
from sitl.limits import clip_python as clip
from sitl.model.state import Controls

# Flare pitch law: rad of pitch per m/s of sink-rate error, and per m of it integrated.
FLARE_PITCH_KP_RAD_PER_MPS = math.radians(4.0)
FLARE_PITCH_KI_RAD_PER_M = math.radians(3.0)
# The flare's sink at its start is taken at least this [m/s] (its time constant finite).
MIN_FLARE_START_SINK_MPS = 0.5
# In the flare, a sink under this [m/s] for this long [s] while the wheels read under
# this height [m] means the runway carries the aircraft (the flare never asks for less
# than land_flare_sink_mps, 0.4 m/s by default).
ON_RUNWAY_SINK_MPS = 0.15
ON_RUNWAY_LEVEL_S = 1.0
ON_RUNWAY_MAX_HEIGHT_M = 3.0
# The estimate's height may be this far [m] off after a flight (0.9-1.5 m seen at rest
# after landing): only this far below the touchdown height is the aircraft surely down.
ON_RUNWAY_HEIGHT_DOUBT_M = 2.0
# Below this many flare heights the bank is limited to land_max_bank_rad.
LOW_BANK_FLARE_HEIGHTS = 2.0


class LandPhase(Enum):
    """Where a landing is."""

    APPROACH = "approach"
    FLARE = "flare"
    ROLLOUT = "rollout"
    STOPPED = "stopped"


class LandingState(NamedTuple):
    """A landing in progress: the line (origin: the land point), phase and memories."""

    line: RunwayLine
    approach_alt_rel_m: float  # the glide path never asks for more [m above home]
    # the estimate's CG height above home [m] at rest on the field (measured at the
    # take-off roll; gear_height_m after an air start): wheel heights are taken from it
    field_alt_rel_m: float = math.nan
    phase: LandPhase = LandPhase.APPROACH
    flare_start_sink_mps: float = 0.0
    flare_pitch_base_rad: float = 0.0
    flare_integrator_rad: float = 0.0
    touchdown_s: float | None = None
    level_since_s: float | None = None  # in the flare, no sink since then [s]


class LandingOutput(NamedTuple):
    """One landing step: controls, demands, and the new states."""

    controls: Controls
    bank_cmd_rad: float
    pitch_cmd_rad: float
    alt_cmd_rel_m: float
    airspeed_cmd_mps: float
    guidance: GuidanceOutput | None
    tecs: TecsOutput | None
    state: LandingState
    attitude: AttitudeState
    tecs_state: TecsState


def start_landing(
    start_ne: Vector2,
    land_ne: Vector2,
    approach_alt_rel_m: float,
    course_rad: float,
    field_alt_rel_m: float,
) -> LandingState:
    """A landing at ``land_ne`` [m] along the leg from ``start_ne`` (or the course if none).

    ``field_alt_rel_m``: the estimate's CG height above home at rest on the field [m].
    """
    dn, de = land_ne[0] - start_ne[0], land_ne[1] - start_ne[1]
    heading = math.atan2(de, dn) if math.hypot(dn, de) > 1.0 else course_rad
    return LandingState(RunwayLine(land_ne, heading), approach_alt_rel_m, field_alt_rel_m)


def glide_path_alt_rel_m(
    state: LandingState, position_ne: Vector2, params: AutopilotParams
) -> float:
    """The glide path's CG height above home [m] here (module docstring)."""
    before = max(0.0, -state.line.along_m(position_ne))
    path = state.field_alt_rel_m + before * math.tan(params.land_glide_slope_rad)
    return min(path, state.approach_alt_rel_m)


def approach_airspeed_mps(estimate: Estimate, params: AutopilotParams) -> float:
    """The approach CAS as a true airspeed [m/s] (the estimate's TAS/CAS ratio)."""
    ratio = estimate.airspeed_mps / max(estimate.calibrated_airspeed_mps, 1.0)
    ratio = ratio if estimate.calibrated_airspeed_mps > MIN_CONTROL_AIRSPEED_MPS else 1.0
    return params.land_approach_cas_mps * ratio


def landing_step(
    state: LandingState,
    estimate: Estimate,
    position: NavPosition,
    attitude: AttitudeState,
    tecs_state: TecsState,
    params: AutopilotParams,
    dt_s: float,
) -> LandingOutput:
    """The controls of one step of a landing (module docstring)."""
    p = params
    now = estimate.time_s
    height = position.alt_rel_m - state.field_alt_rel_m  # the wheels above the field
    vn, ve, vd = estimate.velocity_ned_mps
    ground_speed = math.hypot(vn, ve)
    speed_cmd = approach_airspeed_mps(estimate, p)
    # phase changes (one way)
    if state.phase is LandPhase.APPROACH and height < p.land_flare_height_m:
        state = state._replace(
            phase=LandPhase.FLARE,
            flare_start_sink_mps=max(vd, MIN_FLARE_START_SINK_MPS),
            flare_pitch_base_rad=estimate.pitch_rad,
        )
    if state.phase is LandPhase.FLARE:
        # the wheels are down below the touchdown height, or when the sink has stayed
        # near zero although the flare asks for land_flare_sink_mps: the runway carries
        # the weight (the estimate's height may be a metre off after a long flight)
        level = vd < ON_RUNWAY_SINK_MPS and height < ON_RUNWAY_MAX_HEIGHT_M
        since = (state.level_since_s if state.level_since_s is not None else now) if level else None
        state = state._replace(level_since_s=since)
        on_runway = since is not None and now - since >= ON_RUNWAY_LEVEL_S
        # (the height alone is not trusted: an estimate reading a metre low would end
        # the flare in the air and drop the nose)
        below = height < p.land_touchdown_height_m - ON_RUNWAY_HEIGHT_DOUBT_M
        if on_runway or below:
            state = state._replace(phase=LandPhase.ROLLOUT, touchdown_s=now)
    if state.phase is LandPhase.ROLLOUT and ground_speed < p.land_stopped_speed_mps:
        state = state._replace(phase=LandPhase.STOPPED)

    holding_nose = (
        state.phase is LandPhase.ROLLOUT
        and state.touchdown_s is not None
        and now - state.touchdown_s < p.land_brake_delay_s
    )
    if state.phase in (LandPhase.ROLLOUT, LandPhase.STOPPED) and not holding_nose:
        aileron, attitude = roll_step(0.0, estimate, attitude, p, dt_s)
        braking = True
        controls = Controls(
            aileron=aileron,
            elevator=0.0,
            rudder=ground_steering_rudder(state.line, position.ne, estimate, p),
            throttle=p.throttle_min,
            brake=p.land_brake if braking else 0.0,
        )
        return LandingOutput(
            controls, 0.0, estimate.pitch_rad, state.field_alt_rel_m, 0.0, None, None, state,
            attitude, tecs_state,
        )  # fmt: skip

    far_end = state.line.point(LINE_LENGTH_M)
    start = state.line.point(-LINE_LENGTH_M)
    guide = guidance.l1_leg(
        position.ne, (vn, ve), start, far_end, p.l1_period_s, p.l1_damping, estimate.heading_rad
    )
    bank = bank_for_lateral_accel_rad(guide.lateral_accel_mps2, estimate, p)
    if height < LOW_BANK_FLARE_HEIGHTS * p.land_flare_height_m:
        bank = clip(bank, -p.land_max_bank_rad, p.land_max_bank_rad)

    if state.phase is LandPhase.APPROACH:
        alt_cmd = glide_path_alt_rel_m(state, position.ne, p)
        on_path = alt_cmd < state.approach_alt_rel_m
        # the path's descent rate fed forward: TECS's demand (h_cmd - h) / tau gets it
        lead = ground_speed * math.tan(p.land_glide_slope_rad) if on_path else 0.0
        tecs_alt = alt_cmd - lead * p.tecs_height_time_constant_s
        tecs_out, tecs_state = tecs_step(
            tecs_alt, speed_cmd, position.alt_rel_m, estimate, tecs_state, p, dt_s
        )
        controls, attitude = attitude_step(
            bank, tecs_out.pitch_rad, tecs_out.throttle, estimate, attitude, p, dt_s
        )
        return LandingOutput(
            controls, bank, tecs_out.pitch_rad, alt_cmd, speed_cmd, guide, tecs_out, state,
            attitude, tecs_state,
        )  # fmt: skip

    # the flare: sink demand proportional to the height, pitch by a PI law on it
    sink_dem = max(
        p.land_flare_sink_mps,
        state.flare_start_sink_mps * max(height, 0.0) / p.land_flare_height_m,
    )
    error = vd - sink_dem  # + sinking faster than asked: pitch up
    integrator = state.flare_integrator_rad + FLARE_PITCH_KI_RAD_PER_M * error * dt_s
    pitch_cmd = state.flare_pitch_base_rad + FLARE_PITCH_KP_RAD_PER_MPS * error + integrator
    pitch_cmd = clip(pitch_cmd, 0.0, p.land_flare_pitch_max_rad)
    if pitch_cmd in (0.0, p.land_flare_pitch_max_rad):
        integrator = state.flare_integrator_rad  # anti-windup
    state = state._replace(flare_integrator_rad=integrator)
    if holding_nose:
        bank = 0.0
    controls, attitude = attitude_step(bank, pitch_cmd, p.throttle_min, estimate, attitude, p, dt_s)
    if holding_nose:
        controls = replace(
            controls, rudder=ground_steering_rudder(state.line, position.ne, estimate, p)
        )
    alt_cmd = state.field_alt_rel_m + p.land_flare_height_m * sink_dem / state.flare_start_sink_mps
    return LandingOutput(
        controls, bank, pitch_cmd, alt_cmd, speed_cmd, guide, None, state, attitude, tecs_state
    )
