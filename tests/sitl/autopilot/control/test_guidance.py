"""L1 guidance on known geometry (Park, Deyst & How 2004; AP_L1_Control's form)."""

import math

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


def test_on_the_leg_the_l1_angle_is_limited_to_45_degrees():
    # 1 km right of the leg, far beyond L1: sin(eta1) clipped to sqrt(1/2)
    out = l1_leg((500.0, 1000.0), (V, 0.0), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING)
    assert out.phase == "track"
    assert out.nu_rad == pytest.approx(-math.pi / 4.0, rel=1e-12)
    assert out.lateral_accel_mps2 == pytest.approx(-K * V * V / L1 * math.sqrt(0.5), rel=1e-12)


def test_past_the_end_and_a_degenerate_leg_fly_to_the_end():
    # more than PAST_END_TIME_S of ground speed beyond the end, flying on: turn back
    beyond = 4000.0 + V * g.PAST_END_TIME_S + 10.0
    out = l1_leg((beyond, 0.0), (V, 0.0), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING)
    assert out.phase == "to-end" and out.distance_to_target_m == pytest.approx(beyond - 4000.0)
    assert abs(out.nu_rad) == pytest.approx(math.pi / 2.0)  # eta saturated at 90 deg
    # a leg shorter than MIN_LEG_LENGTH_M: straight at its end, 100 m east, flying north
    end = (0.0, 100.0)
    out = l1_leg((0.0, 0.0), (V, 0.0), end, end, PERIOD_S, DAMPING)
    assert out.phase == "to-end" and out.cross_track_m == 0.0 and out.along_track_m == 0.0
    assert out.nu_rad == pytest.approx(math.pi / 2.0)  # the end is 90 deg right
    assert out.lateral_accel_mps2 == pytest.approx(K * V * V / L1)


def test_standing_still_the_heading_gives_the_direction():
    # no ground speed: MIN_GROUND_SPEED_MPS along the heading (east), the leg north
    out = l1_leg((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING, math.pi / 2)
    speed = g.MIN_GROUND_SPEED_MPS
    l1 = l1_distance_m(speed, PERIOD_S, DAMPING)
    assert out.nu_rad == pytest.approx(-math.pi / 2.0)  # the leg is 90 deg left
    assert out.lateral_accel_mps2 == pytest.approx(-K * speed * speed / l1)


def test_a_nan_position_gives_a_nan_demand_not_a_number():
    out = l1_leg((math.nan, 0.0), (V, 0.0), (0.0, 0.0), (4000.0, 0.0), PERIOD_S, DAMPING)
    assert math.isnan(out.lateral_accel_mps2)


def test_inside_the_circle_the_pd_pushes_out_and_the_centripetal_is_floored():
    # 100 m inside a clockwise 500 m circle, tangent (east, north of the centre)
    out = l1_loiter((400.0, 0.0), (0.0, V), (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    omega = 2.0 * math.pi / PERIOD_S
    assert out.phase == "circle" and out.cross_track_m == pytest.approx(-100.0)
    assert out.lateral_accel_mps2 == pytest.approx(-100.0 * omega * omega + V * V / 400.0)
    # nearly at the centre: the centripetal term uses half the radius, not the distance
    near = l1_loiter((10.0, 0.0), (0.0, V), (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    pd = -490.0 * omega * omega
    assert near.lateral_accel_mps2 == pytest.approx(pd + V * V / 250.0)


def test_flying_the_wrong_way_round_outward_the_pd_does_not_turn_away():
    # 50 m inside a clockwise circle, north of the centre, flying west and outward:
    # the PD (inward, a left turn) is clipped at 0, the centripetal term turns right
    velocity = (5.0, -V)
    out = l1_loiter((450.0, 0.0), velocity, (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    assert out.phase == "circle"
    assert out.lateral_accel_mps2 == pytest.approx(V * V / 450.0, rel=1e-12)
    # the same going round the asked way (east): the PD acts
    right_way = l1_loiter((450.0, 0.0), (5.0, V), (0.0, 0.0), 500.0, 1, PERIOD_S, DAMPING)
    omega = 2.0 * math.pi / PERIOD_S
    pd = -50.0 * omega * omega + 5.0 * 2.0 * DAMPING * omega
    assert right_way.lateral_accel_mps2 == pytest.approx(pd + V * V / 450.0, rel=1e-12)
