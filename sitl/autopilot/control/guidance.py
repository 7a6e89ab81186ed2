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

``l1_leg`` and ``l1_loiter`` run at the navigation rate: they are written flat (the
vector helpers and clips inlined, ``x = low if x < low else x`` being ``max(x, low)``
to the bit), expression for expression the arithmetic of the helpers, so that the
results are the same bits.
"""

import math
from typing import NamedTuple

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
# A named tuple built from a tuple of all its fields, at half the cost of calling the class.
_new_tuple = tuple.__new__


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
    """L1 on the leg from ``start_ne`` to ``end_ne`` [m] (AP_L1_Control::update_waypoint)."""
    vn, ve = velocity_ne
    speed = math.hypot(vn, ve)
    if speed < MIN_GROUND_SPEED_MPS:  # (_ground_velocity)
        vn = MIN_GROUND_SPEED_MPS * math.cos(heading_rad)
        ve = MIN_GROUND_SPEED_MPS * math.sin(heading_rad)
        speed = MIN_GROUND_SPEED_MPS
    # l1_distance_m (speed is at least MIN_GROUND_SPEED_MPS here, or NaN: max is a no-op)
    l1 = damping * period_s * speed / math.pi
    pn, pe = position_ne
    sn, se = start_ne
    en, ee = end_ne
    leg_n, leg_e = en - sn, ee - se
    leg_length = math.hypot(leg_n, leg_e)
    from_n, from_e = pn - sn, pe - se
    to_end_offset = (pn - en, pe - ee)
    distance_to_end = math.hypot(*to_end_offset)
    if leg_length < 1e-3:  # a degenerate leg: fly to its end
        nu = _to_point_nu(to_end_offset, (vn, ve))
        phase, cross, along = "to-end", 0.0, 0.0
    else:
        dn, de = leg_n / leg_length, leg_e / leg_length
        along = from_n * dn + from_e * de
        cross = dn * from_e - de * from_n  # + right of the leg
        start_distance = math.hypot(from_n, from_e)
        if (
            start_distance > l1
            and along / (1.0 if start_distance < 1.0 else start_distance) < BEHIND_START_COSINE
        ):
            nu, phase = _to_point_nu((from_n, from_e), (vn, ve)), "to-start"
        elif along > leg_length + speed * PAST_END_TIME_S:
            nu, phase = _to_point_nu(to_end_offset, (vn, ve)), "to-end"
        else:
            nu2 = math.atan2(vn * de - ve * dn, vn * dn + ve * de)
            sine_nu1 = -cross / (0.1 if l1 < 0.1 else l1)
            sine_nu1 = -MAX_SINE_NU1 if sine_nu1 < -MAX_SINE_NU1 else sine_nu1
            sine_nu1 = MAX_SINE_NU1 if sine_nu1 > MAX_SINE_NU1 else sine_nu1
            nu, phase = math.asin(sine_nu1) + nu2, "track"
    nu = _MIN_NU_RAD if nu < _MIN_NU_RAD else nu
    nu = _MAX_NU_RAD if nu > _MAX_NU_RAD else nu
    accel = 4.0 * damping * damping * speed * speed / l1 * math.sin(nu)  # l1_gain
    return _new_tuple(GuidanceOutput, (accel, cross, distance_to_end, along, nu, phase))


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
    """L1 circle following (AP_L1_Control::update_loiter): capture, then the circle."""
    vn, ve = velocity_ne
    speed = math.hypot(vn, ve)
    if speed < MIN_GROUND_SPEED_MPS:  # (_ground_velocity)
        vn = MIN_GROUND_SPEED_MPS * math.cos(heading_rad)
        ve = MIN_GROUND_SPEED_MPS * math.sin(heading_rad)
        speed = MIN_GROUND_SPEED_MPS
    l1 = damping * period_s * speed / math.pi  # l1_distance_m (see l1_leg)
    k_l1 = 4.0 * damping * damping  # l1_gain
    off_n, off_e = position_ne[0] - center_ne[0], position_ne[1] - center_ne[1]
    distance = math.hypot(off_n, off_e)
    if distance < 1e-6:  # (_unit with the velocity's direction as the fallback)
        un, ue = _unit((vn, ve), (1.0, 0.0))
    else:
        un, ue = off_n / distance, off_e / distance
    # capture: fly toward the centre (_to_point_nu)
    across = un * ve - ue * vn  # + velocity to the right of the outward direction
    radial_speed = vn * un + ve * ue  # + outward
    nu = math.atan2(across, -radial_speed)
    nu = _MIN_NU_RAD if nu < _MIN_NU_RAD else nu
    nu = _MAX_NU_RAD if nu > _MAX_NU_RAD else nu
    accel_capture = k_l1 * speed * speed / l1 * math.sin(nu)
    # the circle: PD on the radial error, centripetal feed-forward
    omega = _TWO_PI / period_s
    kx, kv = omega * omega, 2.0 * damping * omega
    radial_error = distance - radius_m  # + outside
    pd = radial_error * kx + radial_speed * kv
    tangential = across * direction  # + going round the asked way
    if radial_speed > 0.0 and tangential < 0.0:
        pd = 0.0 if pd < 0.0 else pd  # flying the wrong way round: do not let the PD turn us away
    smallest = MIN_CENTRIPETAL_RADIUS_FRACTION * radius_m
    circle_radius = radius_m + radial_error
    centripetal = (
        tangential * tangential / (circle_radius if circle_radius > smallest else smallest)
    )
    accel_circle = direction * (pd + centripetal)
    # capture while outside the circle and asking for less turn than the circle would
    if radial_error > 0.0 and direction * accel_capture < direction * accel_circle:
        return _new_tuple(
            GuidanceOutput, (accel_capture, radial_error, distance, 0.0, nu, "capture")
        )
    return _new_tuple(GuidanceOutput, (accel_circle, radial_error, distance, 0.0, nu, "circle"))


def _clip(value: float, low: float, high: float) -> float:
    return min(max(value, low), high)
