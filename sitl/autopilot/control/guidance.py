"""L1 lateral guidance: straight legs between waypoints and loiter circles.

The nonlinear guidance law of S. Park, J. Deyst and J. P. How, "A New Nonlinear
Guidance Logic for Trajectory Tracking", AIAA GNC 2004-4900: steer toward a point a
distance L1 ahead on the path with the lateral acceleration

    a = K V^2 / L1 sin(eta),

eta the angle from the ground velocity to the line of sight to that point. In the
form of ArduPilot's AP_L1_Control (which cites the paper): L1 = zeta T V / pi from
a period T and damping zeta, K = 4 zeta^2 (K = 2 at zeta = 1/sqrt(2), the paper's),
and on a circle a PD law on the radial error with the centripetal acceleration fed
forward, switched in where it asks for more turn than the capture.

Positions are local north/east [m] around the home (``sitl.geodesy.LocalFrame``: a
flat-earth projection with the WGS-84 radii of curvature at the home); velocities are over the
ground, NED [m/s]. A lateral acceleration is + to the right; the cross-track error
is + when the aircraft is right of the leg; a loiter direction is +1 clockwise
(right turns), -1 counter-clockwise.

``l1_leg`` and ``l1_loiter`` run at the navigation rate, written with the vector
helpers below and sitl's one clip (``sitl.limits``, as Python).
"""

import math
from typing import NamedTuple

from sitl.limits import clip_python as clip

Vector2 = tuple[float, float]

# AP_L1_Control: the L1 point's angle to the track is limited to 45 deg (sin 0.7071),
MAX_SINE_NU1 = math.sqrt(0.5)
# behind the leg's start by more than 135 deg: fly to the start first (cos 135 deg),
BEHIND_START_COSINE = -math.sqrt(0.5)
# and more than this many seconds of ground speed past its end: fly back to the end.
PAST_END_TIME_S = 3.0
# Lower bound of the ground speed [m/s] in L1 (a hovering aircraft still has a heading).
MIN_GROUND_SPEED_MPS = 0.1
# A loiter's PD demand is not allowed to turn away while flying the wrong way round;
# the centripetal term uses at least half the radius.
MIN_CENTRIPETAL_RADIUS_FRACTION = 0.5
# The L1 angle's range [rad] and a full turn [rad].
_MAX_NU_RAD = math.pi / 2.0
_MIN_NU_RAD = -math.pi / 2.0
_TWO_PI = 2.0 * math.pi
# A leg shorter than this [m] has no direction to track: it is flown to its end.
MIN_LEG_LENGTH_M = 1e-3
# Lower bound of L1 [m] in the track's sin(eta) = -cross / L1 (no division by zero).
MIN_L1_M = 0.1


class GuidanceOutput(NamedTuple):
    """One L1 step: lateral acceleration demand and the geometry behind it (SI)."""

    lateral_accel_mps2: float  # + to the right
    cross_track_m: float  # + right of the leg; on a circle: distance from the centre - radius
    distance_to_target_m: float  # to the leg's end, or to the circle's centre
    along_track_m: float  # from the leg's start along it (0 on a circle)
    nu_rad: float  # the L1 angle eta
    phase: str  # "track", "to-start", "to-end", "capture" or "circle"


def l1_distance_m(ground_speed_mps: float, period_s: float, damping: float) -> float:
    """L1 [m]: zeta T V / pi (AP_L1_Control::nav_bearing and Park et al. eq. for T)."""
    return damping * period_s * max(ground_speed_mps, MIN_GROUND_SPEED_MPS) / math.pi


def l1_gain(damping: float) -> float:
    """K_L1 = 4 zeta^2 (2 at zeta = 1/sqrt 2, Park et al.'s gain)."""
    return 4.0 * damping * damping


def leg_cross_track_m(
    start_ne_m: Vector2, target_ne_m: Vector2, north_m: float, east_m: float
) -> float:
    """The cross-track [m, + right] of the point (north, east) from the leg start -> target.

    All in one local north/east frame [m]; a leg of no length: the distance to its target.
    """
    sn, se = start_ne_m
    tn, te = target_ne_m
    dn, de = tn - sn, te - se
    length = math.hypot(dn, de)
    if length > 0.0:
        return (dn * (east_m - se) - de * (north_m - sn)) / length
    return math.hypot(north_m - tn, east_m - te)


def _cross(a: Vector2, b: Vector2) -> float:
    """A x b for (north, east) vectors: + when b points to the right of a (clockwise)."""
    return a[0] * b[1] - a[1] * b[0]


def _dot(a: Vector2, b: Vector2) -> float:
    return a[0] * b[0] + a[1] * b[1]


def _unit(v: Vector2, fallback: Vector2) -> Vector2:
    length = math.hypot(*v)
    if length < 1e-6:
        return fallback
    return v[0] / length, v[1] / length


def _ground_velocity(velocity_ne: Vector2, heading_rad: float) -> tuple[Vector2, float]:
    """The ground velocity and speed, with the heading's direction when (nearly) still."""
    speed = math.hypot(*velocity_ne)
    if speed < MIN_GROUND_SPEED_MPS:
        return (
            MIN_GROUND_SPEED_MPS * math.cos(heading_rad),
            MIN_GROUND_SPEED_MPS * math.sin(heading_rad),
        ), MIN_GROUND_SPEED_MPS
    return velocity_ne, speed


def _to_point_nu(offset: Vector2, velocity: Vector2) -> float:
    """The L1 angle when flying straight at a point ``offset`` = aircraft - point."""
    unit = _unit(offset, _unit(velocity, (1.0, 0.0)))
    # the line of sight is -unit: nu is the angle from the velocity to it (+ to the right)
    return math.atan2(_cross(unit, velocity), -_dot(velocity, unit))


def l1_leg(
    position_ne: Vector2,
    velocity_ne: Vector2,
    start_ne: Vector2,
    end_ne: Vector2,
    period_s: float,
    damping: float,
    heading_rad: float = 0.0,
) -> GuidanceOutput:
    """L1 on the leg from ``start_ne`` to ``end_ne`` [m] (AP_L1_Control::update_waypoint).

    On the leg: eta = asin(-cross / L1) (at most 45 deg) plus the angle from the
    ground velocity to the leg. Far behind the start, or past the end, it flies
    straight at that point; a leg shorter than a millimetre is flown to its end.
    """
    velocity, speed = _ground_velocity(velocity_ne, heading_rad)
    l1 = l1_distance_m(speed, period_s, damping)
    leg = (end_ne[0] - start_ne[0], end_ne[1] - start_ne[1])
    leg_length = math.hypot(*leg)
    from_start = (position_ne[0] - start_ne[0], position_ne[1] - start_ne[1])
    to_end = (position_ne[0] - end_ne[0], position_ne[1] - end_ne[1])
    if leg_length < MIN_LEG_LENGTH_M:
        nu, phase, cross, along = _to_point_nu(to_end, velocity), "to-end", 0.0, 0.0
    else:
        direction = (leg[0] / leg_length, leg[1] / leg_length)
        along, cross = _dot(from_start, direction), _cross(direction, from_start)
        start_distance = math.hypot(*from_start)
        if start_distance > l1 and along / max(start_distance, 1.0) < BEHIND_START_COSINE:
            nu, phase = _to_point_nu(from_start, velocity), "to-start"
        elif along > leg_length + speed * PAST_END_TIME_S:
            nu, phase = _to_point_nu(to_end, velocity), "to-end"
        else:
            nu2 = math.atan2(_cross(velocity, direction), _dot(velocity, direction))
            sine_nu1 = clip(-cross / max(l1, MIN_L1_M), -MAX_SINE_NU1, MAX_SINE_NU1)
            nu, phase = math.asin(sine_nu1) + nu2, "track"
    nu = clip(nu, _MIN_NU_RAD, _MAX_NU_RAD)
    accel = l1_gain(damping) * speed * speed / l1 * math.sin(nu)
    return GuidanceOutput(accel, cross, math.hypot(*to_end), along, nu, phase)


def l1_loiter(
    position_ne: Vector2,
    velocity_ne: Vector2,
    center_ne: Vector2,
    radius_m: float,
    direction: int,
    period_s: float,
    damping: float,
    heading_rad: float = 0.0,
) -> GuidanceOutput:
    """L1 circle following (AP_L1_Control::update_loiter): capture, then the circle.

    The capture flies straight at the centre; on the circle a PD law on the radial
    error [m] (natural frequency 2 pi / period, damping zeta) plus the centripetal
    acceleration of the ground speed round it. The capture is flown while outside
    the circle and asking for less turn than the circle's law.
    """
    velocity, speed = _ground_velocity(velocity_ne, heading_rad)
    l1 = l1_distance_m(speed, period_s, damping)
    offset = (position_ne[0] - center_ne[0], position_ne[1] - center_ne[1])
    distance = math.hypot(*offset)
    outward = _unit(offset, _unit(velocity, (1.0, 0.0)))
    nu = clip(_to_point_nu(offset, velocity), _MIN_NU_RAD, _MAX_NU_RAD)
    accel_capture = l1_gain(damping) * speed * speed / l1 * math.sin(nu)
    omega = _TWO_PI / period_s
    kx, kv = omega * omega, 2.0 * damping * omega
    radial_speed = _dot(velocity, outward)  # + outward
    radial_error = distance - radius_m  # + outside
    pd = radial_error * kx + radial_speed * kv
    tangential = _cross(outward, velocity) * direction  # + going round the asked way
    if radial_speed > 0.0 and tangential < 0.0:
        pd = max(pd, 0.0)  # flying the wrong way round: the PD may not turn us away
    smallest = MIN_CENTRIPETAL_RADIUS_FRACTION * radius_m
    centripetal = tangential * tangential / max(smallest, radius_m + radial_error)
    accel_circle = direction * (pd + centripetal)
    if radial_error > 0.0 and direction * accel_capture < direction * accel_circle:
        return GuidanceOutput(accel_capture, radial_error, distance, 0.0, nu, "capture")
    return GuidanceOutput(accel_circle, radial_error, distance, 0.0, nu, "circle")
