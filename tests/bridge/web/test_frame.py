"""bridge.web.frame and bridge.web.scene: the page's frame and scene of a real FlightLoop."""

import math

import pytest

from bridge.mqtt import telemetry as mqtt_telemetry
from bridge.run.builtin import BuiltinRequest, MissionPlan, build_loop
from bridge.web import frame as web_frame
from bridge.web import scene as web_scene
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft

HOME = LocalFrame(35.1452, -106.7953, 1779.0)


def items() -> tuple[MissionItem, ...]:
    return (
        MissionItem.waypoint(*HOME.to_geodetic(1200.0, 0.0), 300.0),
        MissionItem(Command.NAV_LOITER_UNLIM, *HOME.to_geodetic(0.0, 1200.0), 300.0, param3=250.0),
        MissionItem(Command.NAV_LOITER_TURNS, *HOME.to_geodetic(600.0, 600.0), 200.0),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH),
    )


@pytest.fixture(scope="module")
def loop():
    plan = MissionPlan(items(), HOME, "test")
    loop, _ = build_loop(BuiltinRequest(aircraft=load_aircraft("c172"), mission=plan))
    for _ in range(100):
        assert loop.step_update()
    return loop


def test_the_frame_says_what_mqtt_says_of_the_same_truth(loop):
    truth = loop.truth
    frame = web_frame.truth_frame(truth, loop.home, loop.controls)
    attitude = mqtt_telemetry.attitude(
        truth.time_s, truth.quaternion, truth.angular_rate_body_radps
    )
    position = mqtt_telemetry.position(
        truth.time_s, truth.lat_deg, truth.lon_deg, truth.alt_msl_m, loop.home.alt_msl_m,
        loop.home.to_ne(truth.lat_deg, truth.lon_deg),
    )  # fmt: skip
    velocity = mqtt_telemetry.velocity(truth.time_s, truth.velocity_ned_mps)
    for key in ("roll_deg", "pitch_deg", "heading_deg"):
        assert frame[key] == attitude[key]
    assert (frame["north_m"], frame["east_m"], frame["alt_m"]) == (
        position["north_m"], position["east_m"], position["alt_rel_m"],
    )  # fmt: skip
    assert frame["gs_mps"] == velocity["ground_speed_mps"]
    assert frame["vs_mps"] == velocity["climb_mps"]
    assert frame["throttle"] == loop.controls.throttle
    assert 20.0 < frame["cas_mps"] < frame["tas_mps"]  # 2 km up: CAS below TAS


def test_the_autopilot_fields_name_the_mode_item_and_distance_to_go(loop):
    truth = loop.truth
    north, east = loop.home.to_ne(truth.lat_deg, truth.lon_deg)
    fields = web_frame.autopilot_fields(loop.autopilot, north, east)
    assert fields["mode"] == "AUTO" and fields["armed"] is True and fields["current"] == 0
    assert fields["target_alt_m"] == pytest.approx(300.0, abs=1.0)
    assert fields["dist_to_go_m"] == pytest.approx(math.hypot(1200.0 - north, east), abs=1.0)


def test_the_scene_places_items_and_circles_in_the_local_frame():
    scene = web_scene.scene(
        HOME, math.radians(40.0), items(), load_aircraft("c172"), 500.0, "builtin"
    )
    wp, loiter, turns, rtl = scene["items"]
    assert (wp["north_m"], wp["east_m"]) == pytest.approx((1200.0, 0.0), abs=0.01)
    assert wp["loiter_radius_m"] is None
    assert loiter["loiter_radius_m"] == 250.0  # param3
    assert turns["loiter_radius_m"] == 500.0  # 0: the autopilot's WP_LOITER_RAD
    assert rtl["command"] == "NAV_RETURN_TO_LAUNCH" and rtl["loiter_radius_m"] == 500.0
    assert (rtl["north_m"], rtl["east_m"]) == (0.0, 0.0)
    assert scene["runway"]["heading_deg"] == pytest.approx(40.0)
    aircraft = scene["aircraft"]
    assert aircraft["span_m"] == pytest.approx(11.0, abs=0.1)  # the c172's
    assert 0 < aircraft["chord_m"] < 2.0 and aircraft["length_m"] == pytest.approx(8.25, abs=0.1)
