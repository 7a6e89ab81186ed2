"""The mission executor sequences items, counts DO_JUMPs, skips what it cannot fly,
and the autopilot changes mode on its events."""

import math

import pytest

from sitl.autopilot.autopilot import Autopilot
from sitl.autopilot.mission.executor import (
    Command,
    MissionExecutor,
    MissionItem,
    NavKind,
    NavPosition,
)
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import C172_PARAMS
from sitl.geodesy import LocalFrame
from tests.sitl.autopilot.control.test_laws import estimate

HOME = LocalFrame(35.0, -106.0, 1600.0)


def wp(north_m: float, east_m: float, alt_m: float = 300.0, **params: float) -> MissionItem:
    lat, lon = HOME.to_geodetic(north_m, east_m)
    return MissionItem.waypoint(lat, lon, alt_m, **params)


def at(north_m: float, east_m: float, alt_m: float = 300.0) -> NavPosition:
    return NavPosition(north_m, east_m, alt_m, 0.0)


def fly_to_each_target(executor: MissionExecutor, steps: int = 20) -> list[int | None]:
    """Teleport onto each target in turn: the order of the items flown."""
    flown = []
    position = at(0.0, 0.0)
    for k in range(steps):
        target = executor.update(float(k), position)
        if target is None:
            break
        flown.append(target.seq)
        position = at(*target.target_ne_m)
    return flown


def test_waypoints_in_order_with_reached_events_and_the_leg_starts():
    items = [wp(1000.0, 0.0), wp(1000.0, 1000.0), wp(0.0, 1000.0)]
    executor = MissionExecutor(items, HOME, 100.0, 400.0)
    first = executor.update(0.0, at(0.0, 0.0))
    assert first.kind is NavKind.LEG and first.seq == 0
    assert first.start_ne_m == (0.0, 0.0)
    assert first.target_ne_m == pytest.approx((1000.0, 0.0), abs=1e-6)
    assert executor.update(1.0, at(500.0, 0.0)).seq == 0  # not there yet
    second = executor.update(2.0, at(950.0, 10.0))  # within 100 m
    assert second.seq == 1
    assert second.start_ne_m == pytest.approx((1000.0, 0.0), abs=1e-6)  # from the last wp
    reached = [e for e in executor.events if e.kind == "reached"]
    assert len(reached) == 1 and reached[0].seq == 0 and reached[0].time_s == 2.0
    assert reached[0].numbers["distance_m"] == pytest.approx(math.hypot(50.0, 10.0), rel=1e-6)
    assert executor.update(3.0, at(1000.0, 1000.0)).seq == 2
    assert executor.update(4.0, at(0.0, 1000.0)) is None
    assert executor.complete and executor.events[-1].kind == "complete"


def test_a_waypoint_overflown_outside_its_radius_is_passed_not_reached():
    executor = MissionExecutor([wp(1000.0, 0.0), wp(2000.0, 0.0)], HOME, 100.0, 400.0)
    executor.update(0.0, at(0.0, 0.0))
    assert executor.update(1.0, at(1010.0, 300.0)).seq == 1  # beyond the finish line
    assert [e.kind for e in executor.events if e.seq == 0] == ["started", "passed"]


def test_do_jump_repeats_the_given_number_of_times():
    items = [
        wp(1000.0, 0.0),  # 0
        wp(0.0, 1000.0),  # 1
        MissionItem(Command.DO_JUMP, param1=0, param2=2),  # 2: twice more round
        wp(-1000.0, 0.0),  # 3
    ]
    executor = MissionExecutor(items, HOME, 100.0, 400.0)
    assert fly_to_each_target(executor) == [0, 1, 0, 1, 0, 1, 3]
    jumps = [e for e in executor.events if e.kind == "jump"]
    assert [e.message for e in jumps] == ["jump to item 0 (1/2)", "jump to item 0 (2/2)"]


def test_an_unknown_command_is_skipped_with_a_warning():
    items = [
        wp(1000.0, 0.0),
        MissionItem(command=999),
        MissionItem(Command.DO_JUMP, param1=42),
        wp(0.0, 1000.0),
    ]
    executor = MissionExecutor(items, HOME, 100.0, 400.0)
    assert fly_to_each_target(executor) == [0, 3]
    warnings = [e for e in executor.events if e.kind == "warning"]
    assert [(e.seq, e.command) for e in warnings] == [(1, 999), (2, 177)]
    assert "unknown command 999" in warnings[0].message


def test_a_loop_of_do_items_ends_with_a_warning_not_a_hang():
    items = [MissionItem(Command.DO_JUMP, param1=0, param2=-1)]
    executor = MissionExecutor(items, HOME, 100.0, 400.0)
    assert executor.update(0.0, at(0.0, 0.0)) is None
    assert executor.events[-1].kind == "warning"


def test_change_speed_set_home_and_loiters():
    lat, lon = HOME.to_geodetic(2000.0, 0.0)
    items = [
        MissionItem(Command.DO_CHANGE_SPEED, param1=0, param2=42.0),
        MissionItem(Command.DO_SET_HOME, lat, lon, 0.0, param1=0),
        MissionItem(Command.NAV_LOITER_TURNS, lat, lon, 300.0, param1=1, param3=-250.0),
        MissionItem(Command.NAV_LOITER_TIME, lat, lon, 300.0, param1=10.0),
        MissionItem(Command.NAV_LOITER_UNLIM, lat, lon, 300.0),
    ]
    executor = MissionExecutor(items, HOME, 100.0, 400.0)
    target = executor.update(0.0, at(0.0, 0.0))
    assert executor.airspeed_cmd_mps == 42.0
    assert executor.frame.lat_deg == pytest.approx(lat)
    assert target.kind is NavKind.LOITER and target.seq == 2
    assert target.target_ne_m == pytest.approx((0.0, 0.0), abs=1e-6)  # the new home
    assert target.radius_m == 250.0 and target.direction == -1
    # go once round counter-clockwise on the circle, in 10 deg steps
    t = 1.0
    for k in range(38):  # 370 deg: once round with margin
        bearing = -math.radians(10.0 * k)
        target = executor.update(t, at(250.0 * math.cos(bearing), 250.0 * math.sin(bearing)))
        t += 1.0
    assert target.seq == 3 and target.radius_m == 400.0
    executor.update(t, at(400.0, 0.0))  # on the circle: the 10 s start now
    assert executor.update(t + 9.0, at(0.0, 400.0)).seq == 3
    assert executor.update(t + 10.0, at(-400.0, 0.0)).seq == 4
    assert executor.update(t + 1000.0, at(400.0, 0.0)).seq == 4  # for ever


def test_the_autopilot_returns_to_launch_at_the_mission_end_and_changes_modes():
    lat, lon = HOME.to_geodetic(0.0, 0.0)
    here = estimate(lat_deg=lat, lon_deg=lon, alt_msl_m=HOME.alt_msl_m + 300.0)
    pilot = Autopilot(C172_PARAMS, [wp(30.0, 0.0)], HOME)  # reached at once
    pilot.update(here, 0.02)  # starts the waypoint
    # reaches it at the next navigation (nav_rate_hz): the mission is complete
    later = estimate(lat_deg=lat, lon_deg=lon, alt_msl_m=HOME.alt_msl_m + 300.0, time_s=0.1)
    controls = pilot.update(later, 0.02)
    assert pilot.mode is Mode.RTL
    assert [e.kind for e in pilot.events] == ["mode", "started", "reached", "complete", "mode"]
    assert "AUTO -> RTL (mission complete)" in pilot.events[-1].message
    assert -1.0 <= controls.aileron <= 1.0 and 0.0 <= controls.throttle <= 1.0
    pilot.set_mode(Mode.LOITER, time_s=0.004)
    assert pilot.mode is Mode.LOITER and pilot.events[-1].message.startswith("mode RTL -> LOITER")
    pilot.update(here, 0.004)
    assert pilot.status.target.kind is NavKind.LOITER
    assert pilot.status.alt_cmd_rel_m == pytest.approx(300.0)
    pilot.set_guided_target(*HOME.to_geodetic(5000.0, 0.0), 500.0)
    pilot.set_mode(Mode.GUIDED)  # at the next update
    pilot.update(here, 0.004)
    assert pilot.mode is Mode.GUIDED
    assert pilot.status.target.target_ne_m == pytest.approx((5000.0, 0.0), abs=1e-6)
    pilot.set_mode(Mode.MANUAL)
    pilot.update(here, 0.004)
    assert pilot.status.target is None


def test_nav_land_is_a_landing_from_the_last_point_and_ends_when_told():
    lat, lon = HOME.to_geodetic(0.0, 0.0)
    items = [wp(-4000.0, 0.0, 200.0), MissionItem(Command.NAV_LAND, lat, lon, 0.0)]
    ex = MissionExecutor(items, HOME, 100.0, 500.0)
    ex.update(0.0, at(-6000.0, 0.0, 200.0))
    target = ex.update(10.0, at(-3990.0, 0.0, 200.0))  # the waypoint reached: land next
    assert target is not None and target.kind is NavKind.LAND and target.seq == 1
    assert target.start_ne_m == pytest.approx((-4000.0, 0.0), abs=1e-6)
    assert target.target_ne_m == pytest.approx((0.0, 0.0), abs=1e-6)
    assert not [e for e in ex.events if e.kind == "warning"]  # flown, not "unsupported"
    # on, past the land point: the executor waits for the autopilot's word
    assert ex.update(100.0, at(400.0, 0.0, 1.2)) is target and not ex.complete
    ex.land_complete(120.0, at(600.0, 0.0, 1.2))
    assert ex.complete and [e.kind for e in ex.events][-2:] == ["landed", "complete"]
