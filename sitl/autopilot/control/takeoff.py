"""Runway take-off: the ground roll on the runway line, the rotation and the climb.

Phases (``TakeoffPhase``):

- ROLL: full throttle, brakes off, the elevator at ``takeoff_roll_elevator``, wings
  level on the ailerons, and the rudder (nose wheel and rudder together) steering
  onto the runway line: the line through the start position along the start heading,
  or toward the NAV_TAKEOFF's position (``runway_heading_rad``; ``RunwayLine``),
  with the heading demand line heading - atan(cross-track / lookahead)
  (``ground_steering_rudder``). Until the calibrated airspeed reaches
  ``takeoff_rotate_cas_mps``.
- CLIMB: the pitch demand rises at ``takeoff_pitch_rate_radps`` to the take-off pitch
  (NAV_TAKEOFF param1, else ``takeoff_pitch_rad``), lowered when the airspeed falls
  below ``takeoff_min_cas_mps``; full throttle; L1 on the runway line within
  ``takeoff_max_bank_rad``; the rudder steers while the wheels are near the ground
  and damps yaw above. Done at the target altitude less TAKEOFF_ALT_TOLERANCE_M.

Positions are local north/east of the home [m] (``NavPosition``); heights above the
home [m], the field being flat at the home's altitude, so the wheels' height is the
CG's height above home less ``gear_height_m``.
"""

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import NamedTuple

from sitl.autopilot.control import guidance
from sitl.autopilot.control.attitude import (
    AttitudeState,
    attitude_step,
    bank_for_lateral_accel_rad,
    roll_step,
)
from sitl.autopilot.control.guidance import Vector2
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import TAKEOFF_ALT_TOLERANCE_M, NavPosition
from sitl.autopilot.params import AutopilotParams
from sitl.limits import clip_python as clip
from sitl.model.state import Controls

# Far end [m] of the runway line given to L1 (a line, not a leg that ends).
LINE_LENGTH_M = 1.0e5
# The rudder steers the wheels while they are this close [m] to the ground.
STEERING_HEIGHT_M = 1.0
# Pitch demand lowered by this much [rad] per m/s of CAS below takeoff_min_cas_mps.
SLOW_PITCH_GAIN_RAD_PER_MPS = math.radians(1.0)
# Below this pitch demand [rad] the climb does not go (level, speed building).
MIN_CLIMB_PITCH_RAD = 0.0
# While the wheels are on the runway the pitch demand stays below this [rad]: the
# c172's tail skid (JSBSim c172p TAIL_SKID, 3.74 m behind and 0.67 m above the CG)
# touched at 10.2 deg of pitch on the roll (seen here with a 10 deg rotation).
GROUND_PITCH_MAX_RAD = math.radians(8.0)
# A NAV_TAKEOFF's position sets the runway direction when at least this far [m] and
# within this angle [rad] of the heading (else it is not a runway direction).
MIN_TOWARD_DISTANCE_M = 100.0
MAX_TOWARD_ANGLE_RAD = math.radians(30.0)


@dataclass(frozen=True)
class RunwayLine:
    """A straight line on the field: a point north/east [m] and a direction [rad from north]."""

    origin_ne: Vector2
    heading_rad: float

    def cross_track_m(self, ne: Vector2) -> float:
        """Distance [m] of ``ne`` from the line, + to the right of its direction."""
        dn, de = ne[0] - self.origin_ne[0], ne[1] - self.origin_ne[1]
        return -math.sin(self.heading_rad) * dn + math.cos(self.heading_rad) * de

    def along_m(self, ne: Vector2) -> float:
        """Distance [m] of ``ne`` along the line from its origin."""
        dn, de = ne[0] - self.origin_ne[0], ne[1] - self.origin_ne[1]
        return math.cos(self.heading_rad) * dn + math.sin(self.heading_rad) * de

    def point(self, along_m: float) -> Vector2:
        """The point ``along_m`` [m] along the line."""
        return (
            self.origin_ne[0] + along_m * math.cos(self.heading_rad),
            self.origin_ne[1] + along_m * math.sin(self.heading_rad),
        )


def wrap_pi(angle_rad: float) -> float:
    """``angle_rad`` in [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def ground_steering_rudder(
    line: RunwayLine, position_ne: Vector2, estimate: Estimate, params: AutopilotParams
) -> float:
    """Rudder [-1, 1] (+ steers right) holding the runway line on the wheels.

    Heading demand: the line's heading turned toward the line by atan(cross-track /
    ground_lookahead_m); rudder = kp (demand - heading) - kd r.
    """
    cross = line.cross_track_m(position_ne)
    heading_cmd = line.heading_rad - math.atan2(cross, params.ground_lookahead_m)
    error = wrap_pi(heading_cmd - estimate.heading_rad)
    raw = params.ground_steer_kp * error - params.ground_steer_kd * estimate.rates_body_radps[2]
    return clip(raw, -1.0, 1.0)


class TakeoffPhase(Enum):
    """Where a runway take-off is."""

    ROLL = "roll"
    CLIMB = "climb"
    DONE = "done"


class TakeoffState(NamedTuple):
    """A runway take-off in progress: its line, target altitude [m above home], pitch [rad]."""

    line: RunwayLine
    alt_rel_m: float
    pitch_rad: float
    phase: TakeoffPhase = TakeoffPhase.ROLL
    pitch_cmd_rad: float = 0.0  # the rate-limited pitch demand of the climb
    rotated_at_s: float | None = None
    started_at_s: float = 0.0
    # the estimate's height above home [m] at rest when the roll began: the wheels'
    # height is measured from it (ArduPlane zeroes its barometer on the ground too),
    # so a barometer reading a few metres off does not hide the runway
    # (averaged over the ground roll: the estimator has only just settled at its start)
    ground_alt_rel_m: float = 0.0
    ground_samples: int = 1

    def wheel_height_m(self, position: NavPosition) -> float:
        """Height of the wheels above the runway [m], from the height on the roll."""
        return position.alt_rel_m - self.ground_alt_rel_m

    def on_the_roll(self, position: NavPosition) -> "TakeoffState":
        """The state with this ground-roll height in the runway's mean height."""
        n = self.ground_samples + 1
        mean = self.ground_alt_rel_m + (position.alt_rel_m - self.ground_alt_rel_m) / n
        return self._replace(ground_alt_rel_m=mean, ground_samples=n)


class TakeoffOutput(NamedTuple):
    """One take-off step: controls, the demands behind them, the new states."""

    controls: Controls
    bank_cmd_rad: float
    pitch_cmd_rad: float
    guidance: guidance.GuidanceOutput | None
    state: TakeoffState
    attitude: AttitudeState


def runway_heading_rad(
    position: NavPosition, estimate: Estimate, toward_ne: Vector2 | None = None
) -> float:
    """The take-off direction [rad from north].

    Toward ``toward_ne`` (the NAV_TAKEOFF's position, as PX4 reads it) when that is at
    least MIN_TOWARD_DISTANCE_M away and within MAX_TOWARD_ANGLE_RAD of the heading;
    else the heading.
    """
    if toward_ne is not None:
        dn, de = toward_ne[0] - position.north_m, toward_ne[1] - position.east_m
        bearing = math.atan2(de, dn)
        if (
            math.hypot(dn, de) >= MIN_TOWARD_DISTANCE_M
            and abs(wrap_pi(bearing - estimate.heading_rad)) <= MAX_TOWARD_ANGLE_RAD
        ):
            return bearing
    return estimate.heading_rad


def start_takeoff(
    position: NavPosition,
    estimate: Estimate,
    alt_rel_m: float,
    pitch_rad: float | None,
    params: AutopilotParams,
    toward_ne: Vector2 | None = None,
) -> TakeoffState:
    """A take-off from here to ``alt_rel_m`` [m above home] (``runway_heading_rad``)."""
    pitch = params.takeoff_pitch_rad if pitch_rad is None or pitch_rad <= 0.0 else pitch_rad
    pitch = min(pitch, params.pitch_max_rad)
    line = RunwayLine(position.ne, runway_heading_rad(position, estimate, toward_ne))
    return TakeoffState(
        line,
        alt_rel_m,
        pitch,
        started_at_s=estimate.time_s,
        ground_alt_rel_m=position.alt_rel_m,
    )


def wheel_height_m(position: NavPosition, params: AutopilotParams) -> float:
    """Height of the wheels above the field [m] (the field flat at the home's altitude)."""
    return position.alt_rel_m - params.gear_height_m


def takeoff_step(
    state: TakeoffState,
    estimate: Estimate,
    position: NavPosition,
    attitude: AttitudeState,
    params: AutopilotParams,
    dt_s: float,
) -> TakeoffOutput:
    """The controls of one step of a runway take-off (module docstring)."""
    p = params
    cas = estimate.calibrated_airspeed_mps
    now = estimate.time_s
    if state.phase is TakeoffPhase.ROLL and cas >= p.takeoff_rotate_cas_mps:
        state = state._replace(phase=TakeoffPhase.CLIMB, rotated_at_s=now)
    if state.phase is TakeoffPhase.ROLL:
        state = state.on_the_roll(position)
        aileron, attitude = roll_step(0.0, estimate, attitude, p, dt_s)
        rudder = ground_steering_rudder(state.line, position.ne, estimate, p)
        controls = Controls(
            aileron=aileron,
            elevator=p.takeoff_roll_elevator,
            rudder=rudder,
            throttle=p.throttle_max,
        )
        return TakeoffOutput(controls, 0.0, estimate.pitch_rad, None, state, attitude)
    # the climb: pitch to the take-off pitch (lowered when slow), L1 on the line
    slow = max(0.0, p.takeoff_min_cas_mps - cas)
    target_pitch = max(MIN_CLIMB_PITCH_RAD, state.pitch_rad - SLOW_PITCH_GAIN_RAD_PER_MPS * slow)
    on_wheels = state.wheel_height_m(position) < STEERING_HEIGHT_M
    if on_wheels:
        target_pitch = min(target_pitch, GROUND_PITCH_MAX_RAD)
    step = p.takeoff_pitch_rate_radps * dt_s
    previous = state.pitch_cmd_rad if state.rotated_at_s != now else estimate.pitch_rad
    pitch_cmd = clip(target_pitch, previous - step, previous + step)
    vn, ve, _ = estimate.velocity_ned_mps
    guide = guidance.l1_leg(
        position.ne,
        (vn, ve),
        state.line.origin_ne,
        state.line.point(LINE_LENGTH_M),
        p.l1_period_s,
        p.l1_damping,
        estimate.heading_rad,
    )
    bank = bank_for_lateral_accel_rad(guide.lateral_accel_mps2, estimate, p)
    bank = clip(bank, -p.takeoff_max_bank_rad, p.takeoff_max_bank_rad)
    if on_wheels:
        bank = 0.0
    controls, attitude = attitude_step(bank, pitch_cmd, p.throttle_max, estimate, attitude, p, dt_s)
    if on_wheels:
        controls = replace(
            controls, rudder=ground_steering_rudder(state.line, position.ne, estimate, p)
        )
    state = state._replace(pitch_cmd_rad=pitch_cmd)
    if position.alt_rel_m >= state.alt_rel_m - TAKEOFF_ALT_TOLERANCE_M:
        state = state._replace(phase=TakeoffPhase.DONE)
    return TakeoffOutput(controls, bank, pitch_cmd, guide, state, attitude)
