"""L1 guidance on known geometry (Park, Deyst & How 2004; AP_L1_Control's form)."""

import math
import random

import pytest

from sitl.autopilot.control import guidance as g
from sitl.autopilot.control.guidance import l1_distance_m, l1_gain, l1_leg, l1_loiter

PERIOD_S, DAMPING = 17.0, 0.75
V = 50.0
L1 = DAMPING * PERIOD_S * V / math.pi  # 202.9 m
K = 4.0 * DAMPING**2  # 2.25


def test_l1_distance_and_gain():
    assert l1_distance_m(V, PERIOD_S, DAMPING) == pytest.approx(L1)
    assert l1_gain(1.0 / math.sqrt(2.0)) == pytest.approx(2.0)  # the paper's gain


def test_on_the_leg_and_along_it_no_acceleration():
    out = l1_leg((500.0, 0.0), (V, 0.0), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING)
    assert out.lateral_accel_mps2 == pytest.approx(0.0, abs=1e-12)
    assert out.cross_track_m == pytest.approx(0.0)
    assert out.along_track_m == pytest.approx(500.0)
    assert out.distance_to_target_m == pytest.approx(3500.0)
    assert out.phase == "track"


def test_right_of_a_north_leg_turns_left_by_the_l1_law():
    # 50 m east of a northbound leg, flying north: sin(eta) = -50 / L1
    out = l1_leg((500.0, 50.0), (V, 0.0), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING)
    assert out.cross_track_m == pytest.approx(50.0)
    assert out.lateral_accel_mps2 == pytest.approx(-K * V * V / L1 * 50.0 / L1, rel=1e-9)


def test_heading_off_the_leg_on_it_turns_back():
    # on an eastbound leg, heading 10 deg right of it (south of east): turn left
    c, s = math.cos(math.radians(100.0)), math.sin(math.radians(100.0))
    out = l1_leg((0.0, 500.0), (V * c, V * s), (0.0, 0.0), (0.0, 4000.0), PERIOD_S, DAMPING)
    expected = K * V * V / L1 * math.sin(math.radians(-10.0))
    assert out.lateral_accel_mps2 == pytest.approx(expected, rel=1e-9)


def test_far_behind_the_start_flies_to_the_start():
    out = l1_leg((-2000.0, 0.0), (0.0, V), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING)
    assert out.phase == "to-start"
    # the start is north, the aircraft flies east: turn left, saturated at 90 deg
    assert out.lateral_accel_mps2 == pytest.approx(-K * V * V / L1)


def test_on_a_clockwise_circle_the_demand_is_centripetal():
    # north of the centre, on a 500 m circle, flying east: clockwise, tangent
    out = l1_loiter((500.0, 0.0), (0.0, V), (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    assert out.phase == "circle"
    assert out.lateral_accel_mps2 == pytest.approx(V * V / 500.0)
    ccw = l1_loiter((500.0, 0.0), (0.0, -V), (0.0, 0.0), 500.0, -1, PERIOD_S, DAMPING)
    assert ccw.lateral_accel_mps2 == pytest.approx(-V * V / 500.0)


def test_far_from_the_circle_it_flies_to_it():
    # 5 km south of the centre flying north, straight at it: no turn, capture
    out = l1_loiter((-5000.0, 0.0), (V, 0.0), (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    assert out.phase == "capture"
    assert out.lateral_accel_mps2 == pytest.approx(0.0, abs=1e-9)
    assert out.cross_track_m == pytest.approx(4500.0)
    # the centre to the right (east) of a northbound aircraft: a right turn
    right = l1_loiter((0.0, -5000.0), (V, 0.0), (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    assert right.lateral_accel_mps2 > 0.0


# --- the flat (inlined) L1 steps against their readable form, bit for bit


def same_bits(a: float, b: float) -> bool:
    """Equal as IEEE doubles (value and sign of zero), or both NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def reference_leg(position, velocity_ne, start, end, period, damping, heading):
    """l1_leg written with the vector helpers and _clip: (accel, cross, dist, along, nu, phase)."""
    velocity, speed = g._ground_velocity(velocity_ne, heading)
    l1 = l1_distance_m(speed, period, damping)
    leg = (end[0] - start[0], end[1] - start[1])
    leg_length = math.hypot(*leg)
    from_start = (position[0] - start[0], position[1] - start[1])
    to_end = (position[0] - end[0], position[1] - end[1])
    if leg_length < 1e-3:
        nu, phase, cross, along = g._to_point_nu(to_end, velocity), "to-end", 0.0, 0.0
    else:
        direction = (leg[0] / leg_length, leg[1] / leg_length)
        along, cross = g._dot(from_start, direction), g._cross(direction, from_start)
        start_distance = math.hypot(*from_start)
        if start_distance > l1 and along / max(start_distance, 1.0) < g.BEHIND_START_COSINE:
            nu, phase = g._to_point_nu(from_start, velocity), "to-start"
        elif along > leg_length + speed * g.PAST_END_TIME_S:
            nu, phase = g._to_point_nu(to_end, velocity), "to-end"
        else:
            nu2 = math.atan2(g._cross(velocity, direction), g._dot(velocity, direction))
            sine = g._clip(-cross / max(l1, 0.1), -g.MAX_SINE_NU1, g.MAX_SINE_NU1)
            nu, phase = math.asin(sine) + nu2, "track"
    nu = g._clip(nu, -math.pi / 2.0, math.pi / 2.0)
    accel = l1_gain(damping) * speed * speed / l1 * math.sin(nu)
    return accel, cross, math.hypot(*to_end), along, nu, phase


def reference_loiter(position, velocity_ne, center, radius, direction, period, damping, heading):
    """l1_loiter written with the vector helpers and _clip."""
    velocity, speed = g._ground_velocity(velocity_ne, heading)
    l1 = l1_distance_m(speed, period, damping)
    offset = (position[0] - center[0], position[1] - center[1])
    distance = math.hypot(*offset)
    unit = g._unit(offset, g._unit(velocity, (1.0, 0.0)))
    nu = g._clip(g._to_point_nu(offset, velocity), -math.pi / 2.0, math.pi / 2.0)
    capture = l1_gain(damping) * speed * speed / l1 * math.sin(nu)
    omega = 2.0 * math.pi / period
    radial_speed, radial_error = g._dot(velocity, unit), distance - radius
    kx, kv = omega * omega, 2.0 * damping * omega
    pd = radial_error * kx + radial_speed * kv
    tangential = g._cross(unit, velocity) * direction
    if radial_speed > 0.0 and tangential < 0.0:
        pd = max(pd, 0.0)
    centripetal = tangential * tangential / max(0.5 * radius, radius + radial_error)
    circle = direction * (pd + centripetal)
    if radial_error > 0.0 and direction * capture < direction * circle:
        return capture, radial_error, distance, 0.0, nu, "capture"
    return circle, radial_error, distance, 0.0, nu, "circle"


def test_l1_leg_and_loiter_are_their_readable_forms_bit_for_bit():
    rng = random.Random(3)
    special = (math.nan, -0.0, 0.0, 0.05, 1e-4)

    def pick(scale):
        return special[rng.randrange(len(special))] if rng.random() < 0.1 else rng.gauss(0, scale)

    phases = set()
    for k in range(600):
        position, velocity = (pick(3000.0), pick(3000.0)), (pick(40.0), pick(40.0))
        start = (pick(2000.0), pick(2000.0))
        end = start if k % 17 == 0 else (pick(5000.0), pick(5000.0))  # some degenerate
        heading, radius, direction = pick(2.0), abs(pick(600.0)) + 50.0, 1 if k % 2 else -1
        got = l1_leg(position, velocity, start, end, PERIOD_S, DAMPING, heading)
        want = reference_leg(position, velocity, start, end, PERIOD_S, DAMPING, heading)
        assert got.phase == want[5] and all(map(same_bits, got[:5], want[:5])), (k, got, want)
        phases.add(got.phase)
        if k % 3 == 0:  # near the circle: the circle's law, not the capture
            bearing = rng.uniform(-math.pi, math.pi)
            near = radius + pick(30.0)
            position = (start[0] + near * math.cos(bearing), start[1] + near * math.sin(bearing))
        got = l1_loiter(position, velocity, start, radius, direction, PERIOD_S, DAMPING, heading)
        want = reference_loiter(
            position, velocity, start, radius, direction, PERIOD_S, DAMPING, heading
        )
        assert got.phase == want[5] and all(map(same_bits, got[:5], want[:5])), (k, got, want)
        phases.add(got.phase)
    assert phases == {"track", "to-start", "to-end", "capture", "circle"}
