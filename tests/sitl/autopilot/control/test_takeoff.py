"""Runway take-off pieces: TAKEOFF mode and AUTO from the ground, arming, the laws.

Short flights from rest on KAEG's runway (sitl.sim.resting.resting_state, heading 40 deg, the
engine idling), flown on the sensors by FlightLoop; and the steering, glide-path and
parameter checks as plain functions. (The full take-off, circuit and landing is
tests/missions/test_autopilot_runway.py.)
"""

import math
from dataclasses import replace

import pytest

from sitl.autopilot.autopilot import Autopilot
from sitl.autopilot.control.landing import glide_path_alt_rel_m, start_landing
from sitl.autopilot.control.takeoff import RunwayLine, ground_steering_rudder
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import C172_PARAMS
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from tests.missions.test_autopilot_runway import runway_start_config

HOME = LocalFrame(35.1452, -106.7953, 1779.0)  # KAEG reference point, field elevation
HEADING_RAD = math.radians(40.0)


def ground_loop(mission, mode: Mode = Mode.AUTO, armed: bool = True) -> FlightLoop:
    loop = FlightLoop(runway_start_config(HOME), mission, home=HOME, mode=mode)
    assert loop.held == Controls(brake=1.0)  # at rest on the field: brakes until it flies
    loop.autopilot.armed = armed
    return loop


def fly(loop: FlightLoop, until_s: float) -> None:
    while loop.time_s < until_s and loop.step():
        pass
    assert loop.error is None


def alt_rel_m(loop: FlightLoop) -> float:
    return loop.truth.alt_msl_m - HOME.alt_msl_m


def test_takeoff_mode_on_the_ground_rolls_climbs_and_loiters_at_the_takeoff_altitude():
    loop = ground_loop([], mode=Mode.TAKEOFF)
    fly(loop, 58.0)
    pilot = loop.autopilot
    takeoffs = [e.message for e in pilot.events if e.kind == "takeoff"]
    print("\n", takeoffs)
    assert takeoffs[0].startswith("runway take-off (TAKEOFF mode) on heading")
    assert takeoffs[0].endswith("deg to 50 m")
    first = next(e for e in pilot.events if e.kind == "takeoff")
    # the estimator's heading at rest on the 40 deg runway (mag-aligned): measured 39.4 deg
    assert math.degrees(first.numbers["heading_rad"]) == pytest.approx(40.0, abs=1.5)
    assert takeoffs[1].startswith("take-off climb done")
    modes = [e.message for e in pilot.events if e.kind == "mode"]
    assert modes[-1] == "mode TAKEOFF -> LOITER (take-off altitude reached)"
    assert pilot.mode is Mode.LOITER
    liftoff = next(e for e in loop.world.events if e.kind == "liftoff")
    assert 30.0 < liftoff.time_s < 45.0  # measured 36.9 s (rotate at 32.3 m/s CAS)
    assert alt_rel_m(loop) > 40.0


def test_auto_from_the_ground_takes_off_before_its_first_waypoint():
    north, east = 5000.0 * math.cos(HEADING_RAD), 5000.0 * math.sin(HEADING_RAD)
    waypoint = MissionItem.waypoint(*HOME.to_geodetic(north, east), 120.0)
    loop = ground_loop([waypoint])
    fly(loop, 58.0)
    pilot = loop.autopilot
    takeoffs = [e for e in pilot.events if e.kind == "takeoff"]
    print("\n", [e.message for e in takeoffs])
    assert takeoffs[0].message.startswith("runway take-off (AUTO from the ground)")
    assert takeoffs[0].numbers["alt_rel_m"] == pilot.takeoff_alt_rel_m  # 50 m < 120 m
    assert len(takeoffs) == 2 and takeoffs[1].message.startswith("take-off climb done")
    assert pilot.mode is Mode.AUTO and pilot.current_seq == 0
    assert pilot.status.alt_cmd_rel_m == 120.0  # then on to the waypoint's altitude


def test_disarmed_on_the_ground_nothing_moves_until_armed():
    loop = ground_loop([], mode=Mode.TAKEOFF, armed=False)
    fly(loop, 10.0)
    assert loop.controls.brake == 1.0 and loop.controls.throttle == 0.0
    assert math.hypot(*loop.truth.velocity_ned_mps[:2]) < 0.05
    assert loop.autopilot.arm(loop.time_s) is None
    fly(loop, 20.0)
    assert loop.controls.throttle == 1.0 and loop.controls.brake == 0.0
    assert math.hypot(*loop.truth.velocity_ned_mps[:2]) > 5.0  # rolling
    assert loop.autopilot.disarm(loop.time_s) is None  # still on the ground: allowed
    fly(loop, 21.0)
    assert loop.controls.brake == 1.0 and loop.controls.throttle == 0.0


def estimate_at(heading_deg: float, yaw_rate_radps: float = 0.0) -> Estimate:
    return Estimate(
        time_s=0.0,
        quaternion=(1.0, 0.0, 0.0, 0.0),
        roll_rad=0.0,
        pitch_rad=0.0,
        heading_rad=math.radians(heading_deg),
        rates_body_radps=(0.0, 0.0, yaw_rate_radps),
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
        alt_msl_m=HOME.alt_msl_m + 1.2,
        north_m=0.0,
        east_m=0.0,
        velocity_ned_mps=(0.0, 0.0, 0.0),
        airspeed_mps=0.0,
        calibrated_airspeed_mps=0.0,
        gps_ok=True,
    )


def test_ground_steering_turns_toward_the_runway_line():
    line = RunwayLine((0.0, 0.0), 0.0)  # due north
    p = C172_PARAMS
    assert line.cross_track_m((0.0, 5.0)) == pytest.approx(5.0)  # east of it: right
    assert ground_steering_rudder(line, (0.0, 5.0), estimate_at(0.0), p) < 0.0  # steer left
    assert ground_steering_rudder(line, (0.0, -5.0), estimate_at(0.0), p) > 0.0
    assert ground_steering_rudder(line, (0.0, 0.0), estimate_at(-3.0), p) > 0.0  # nose left
    assert ground_steering_rudder(line, (0.0, 0.0), estimate_at(0.0), p) == 0.0
    # the yaw rate damps
    assert ground_steering_rudder(line, (0.0, 0.0), estimate_at(0.0, 0.1), p) < 0.0


def test_the_glide_path_aims_at_the_land_point_and_never_climbs():
    p = C172_PARAMS
    field = 2.7  # the estimate's CG height at rest on the runway (a barometer 1.5 m high)
    state = start_landing((-6000.0, 0.0), (0.0, 0.0), 300.0, 0.0, field)
    slope = math.tan(p.land_glide_slope_rad)
    assert glide_path_alt_rel_m(state, (-1000.0, 0.0), p) == pytest.approx(field + 1000.0 * slope)
    assert glide_path_alt_rel_m(state, (-6000.0, 0.0), p) == 300.0  # capped
    assert glide_path_alt_rel_m(state, (50.0, 0.0), p) == field  # past it


def test_takeoff_and_landing_parameters_are_validated():
    for bad in (
        dict(takeoff_pitch_rad=math.radians(30.0)),  # above pitch_max_rad
        dict(takeoff_rotate_cas_mps=0.0),
        dict(land_glide_slope_rad=math.radians(20.0)),
        dict(land_flare_height_m=0.1),  # below the touchdown height
        dict(land_brake=1.5),
        dict(gear_height_m=-1.0),
        dict(ground_lookahead_m=0.0),
        dict(takeoff_max_bank_rad=math.radians(60.0)),  # above max_bank_rad
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            replace(C172_PARAMS, **bad)


def test_an_autopilot_without_a_ground_start_keeps_the_air_start_takeoff():
    """TAKEOFF in the air (no runway under the wheels) climbs on its course as before."""
    pilot = Autopilot(C172_PARAMS, (), HOME, mode=Mode.TAKEOFF)
    airborne = estimate_at(40.0)._replace(
        alt_msl_m=HOME.alt_msl_m + 300.0, airspeed_mps=50.0, calibrated_airspeed_mps=46.0
    )
    pilot.update(airborne, 0.004)
    assert pilot.status is not None and pilot.status.phase is None
    assert not [e for e in pilot.events if e.kind == "takeoff"]
