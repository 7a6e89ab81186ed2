"""The failsafes in short air-start flights on the sensors (issue 5).

The c172 trimmed at 50 m/s, 300 m above the KAEG field, heading north, flying a
mission on its seeded sensor suite (FlightLoop: sensors -> Estimator -> Autopilot).
Each test pulls one trigger: the ground station's heartbeats stop, the GPS loses its
fix (a World fault) and gets it back, the aircraft starts below the altitude floor,
or the mission leads out of the geofence. Each failsafe reports an AutopilotEvent of
kind "failsafe" (the vehicle turns it into a STATUSTEXT). Measured reaction times in
the comments (seed 1); each flight is 60-120 s of simulated time, a few s of wall.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from sitl.autopilot.estimator import Estimate
from sitl.autopilot.failsafe import GPS_SETTLE_S, FailsafeContext, Failsafes
from sitl.autopilot.flight.log import C_ALT, C_EAST, C_HEADING, C_MODE, C_NORTH, C_ROLL, C_T
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem, NavPosition
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import C172_PARAMS, AutopilotParams
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.faults import ScheduledFault
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

FIELD_M = 1779.0  # KAEG
HOME = LocalFrame(35.1452, -106.7953, FIELD_M)
ALT_REL_M = 300.0
SEED = 1


def north_mission(distance_m: float = 20_000.0, alt_rel_m: float = ALT_REL_M) -> list[MissionItem]:
    """One waypoint ``distance_m`` north of home: straight and level flight."""
    lat, lon = HOME.to_geodetic(distance_m, 0.0)
    return [MissionItem.waypoint(lat, lon, alt_rel_m)]


def air_start_loop(
    params: AutopilotParams, mission: list[MissionItem], alt_rel_m: float = ALT_REL_M, **world
) -> FlightLoop:
    aircraft = load_aircraft("c172")
    cruise = trim(
        aircraft,
        Environment(),
        alt_m=FIELD_M + alt_rel_m,
        airspeed_mps=50.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    config = WorldConfig(
        aircraft=aircraft,
        environment=Environment(ground_alt_m=FIELD_M),
        start=cruise.state,
        seed=SEED,
        **world,
    )
    return FlightLoop(config, mission, params, home=HOME, initial_controls=cruise.controls)


def run(loop: FlightLoop, until_s: float, each_step=None) -> None:
    while loop.time_s < until_s and loop.step():
        if each_step is not None:
            each_step(loop)
    assert loop.error is None


def failsafe_events(loop: FlightLoop):
    return [e for e in loop.autopilot.events if e.kind == "failsafe"]


def mode_changes(loop: FlightLoop):
    return [e for e in loop.autopilot.events if e.kind == "mode"]


# --- ground-station heartbeat loss
LAST_HEARTBEAT_S = 10.0
GCS_TIMEOUT_S = 5.0


def heartbeats_until(last_s: float):
    """A ground station sending a heartbeat every second until ``last_s`` [s]."""

    def feed(loop: FlightLoop) -> None:
        t = loop.time_s
        if t <= last_s + 1e-9 and abs(t - round(t)) < 0.5 * loop.dt_s:
            loop.autopilot.gcs_heartbeat(t)

    return feed


def test_heartbeat_loss_returns_to_launch_after_the_timeout():
    params = replace(C172_PARAMS, fs_gcs_enable=1, fs_gcs_timeout_s=GCS_TIMEOUT_S)
    loop = air_start_loop(params, north_mission())
    run(loop, 25.0, heartbeats_until(LAST_HEARTBEAT_S))
    events = failsafe_events(loop)
    assert len(events) == 1 and "heartbeat lost" in events[0].message and "RTL" in events[0].message
    reaction_s = events[0].time_s - LAST_HEARTBEAT_S
    print(f"\nGCS failsafe {reaction_s:.3f} s after the last heartbeat: {events[0].message}")
    # the checks run with the navigation, at nav_rate_hz: measured 5.100 s
    assert GCS_TIMEOUT_S < reaction_s <= GCS_TIMEOUT_S + 1.0 / params.nav_rate_hz + loop.dt_s
    assert loop.autopilot.mode is Mode.RTL
    assert "AUTO -> RTL (failsafe)" in mode_changes(loop)[-1].message


def test_heartbeat_loss_is_ignored_by_default_and_before_any_heartbeat():
    assert C172_PARAMS.fs_gcs_enable == 0  # ArduPlane's FS_GCS_ENABL default: continue
    loop = air_start_loop(C172_PARAMS, north_mission())
    run(loop, 25.0, heartbeats_until(LAST_HEARTBEAT_S))
    assert not failsafe_events(loop) and loop.autopilot.mode is Mode.AUTO
    # enabled, but no ground station was ever heard: nothing to lose
    params = replace(C172_PARAMS, fs_gcs_enable=1, fs_gcs_timeout_s=GCS_TIMEOUT_S)
    loop = air_start_loop(params, north_mission())
    run(loop, 10.0)
    assert not failsafe_events(loop) and loop.autopilot.mode is Mode.AUTO


# --- GPS loss
GPS_LOSS_S = 20.0
GPS_BACK_S = 50.0


def test_gps_loss_holds_heading_and_altitude_then_returns_to_launch_when_it_is_back():
    loop = air_start_loop(
        C172_PARAMS,
        north_mission(),
        faults=(ScheduledFault("gps-loss", GPS_LOSS_S), ScheduledFault("gps-restore", GPS_BACK_S)),
    )
    run(loop, GPS_BACK_S + GPS_SETTLE_S + 27.0)
    events = failsafe_events(loop)
    assert [("GPS lost" in e.message, "RTL" in e.message) for e in events] == [
        (True, False),
        (False, True),
    ]
    lost, back = events
    print(f"\nGPS loss seen {lost.time_s - GPS_LOSS_S:.2f} s after it: {lost.message}")
    print(f"GPS back seen {back.time_s - GPS_BACK_S:.2f} s after it: {back.message}")
    assert 0.0 <= lost.time_s - GPS_LOSS_S < 0.5  # measured 0.00 s: the next update
    # the hold goes on until the estimator has had the fix back for GPS_SETTLE_S
    assert 0.0 <= back.time_s - GPS_BACK_S - GPS_SETTLE_S < 0.5  # measured 10.00 s
    # while dead-reckoning: wings level on the held heading and altitude (truth)
    log = loop.log()
    held = log[(log[:, C_T] > lost.time_s + 5.0) & (log[:, C_T] < back.time_s)]
    heading_err = np.degrees(
        np.angle(np.exp(1j * (held[:, C_HEADING] - lost.numbers["heading_rad"])))
    )
    alt_err = held[:, C_ALT] - lost.numbers["alt_rel_m"]
    roll = np.degrees(held[:, C_ROLL])
    print(
        f"  hold: heading within {np.abs(heading_err).max():.2f} deg, roll {np.abs(roll).max():.1f}"
    )
    print(f"  altitude within {np.abs(alt_err).max():.1f} m")
    assert np.abs(heading_err).max() < 6.0  # measured 2.0 deg (the gyro's drift)
    assert np.abs(roll).max() < 5.0  # measured 1.8 deg
    assert np.abs(alt_err).max() < 15.0  # measured 1.3 m
    assert loop.autopilot.mode is Mode.RTL
    # and RTL turns for home: 30 s later the aircraft is heading back south
    late = log[log[:, C_T] > back.time_s + 25.0]
    assert np.cos(late[:, C_HEADING]).mean() < 0.0


# --- altitude floor
FLOOR_M = 200.0


def test_below_the_floor_the_aircraft_climbs_first_and_is_never_sent_below_it():
    params = replace(C172_PARAMS, min_alt_rel_m=FLOOR_M)
    # started 150 m above the field, under the 200 m floor; the mission asks for 100 m
    loop = air_start_loop(params, north_mission(alt_rel_m=100.0), alt_rel_m=150.0)
    run(loop, 60.0)
    events = failsafe_events(loop)
    assert [("below" in e.message, "above the floor" in e.message) for e in events] == [
        (True, False),
        (False, True),
    ]
    below, cleared = events
    print(
        f"\nfloor: {below.time_s:.2f} s {below.message}; {cleared.time_s:.1f} s {cleared.message}"
    )
    assert below.time_s <= 1.0 + 2.0 * loop.dt_s  # at the autopilot's first update
    log = loop.log()
    climbing = log[(log[:, C_T] > below.time_s) & (log[:, C_T] < cleared.time_s)]
    assert np.diff(climbing[:, C_ALT]).sum() > 40.0
    after = log[log[:, C_T] > cleared.time_s]
    print(f"  after: altitude {after[:, C_ALT].min():.0f}..{after[:, C_ALT].max():.0f} m")
    assert after[:, C_ALT].min() > FLOOR_M  # the 100 m waypoint is flown at 210 m
    assert abs(after[-1, C_ALT] - (FLOOR_M + params.min_alt_margin_m)) < 10.0


# --- geofence
FENCE_M = 800.0


def test_leaving_the_geofence_returns_to_launch():
    params = replace(C172_PARAMS, fence_radius_m=FENCE_M)
    loop = air_start_loop(params, north_mission(4000.0))
    run(loop, 50.0)
    events = failsafe_events(loop)
    assert len(events) == 1 and "geofence breached" in events[0].message
    distance = events[0].numbers["distance_m"]
    print(f"\nfence: {events[0].time_s:.2f} s {events[0].message}")
    # at the first navigation after the breach (nav_rate_hz), at 50 m/s: measured 800.4 m
    assert FENCE_M < distance < FENCE_M + 50.0 * (1.0 / params.nav_rate_hz + loop.dt_s)
    assert loop.autopilot.mode is Mode.RTL
    log = loop.log()
    after = log[log[:, C_T] > events[0].time_s]
    ranges = np.hypot(after[:, C_NORTH], after[:, C_EAST])
    print(f"  farthest from home after the breach: {ranges.max():.0f} m")
    assert ranges.max() < FENCE_M + 600.0  # the RTL turn (c172 at 40 deg: ~300 m radius)
    assert ranges[-1] < FENCE_M  # back inside
    assert (after[:, C_MODE] == Mode.RTL).all()


def test_the_failsafes_do_not_act_on_the_ground():
    failsafes = Failsafes(replace(C172_PARAMS, fs_gcs_enable=1, fence_radius_m=FENCE_M))
    context = FailsafeContext(0.0, "AUTO", True, False, False, True, None)
    estimate = Estimate.from_truth(load_truth_at_rest())
    position = NavPosition(5000.0, 0.0, 1.2, 0.0)  # outside the fence, on the ground
    context = replace(context, time_s=100.0, last_gcs_heartbeat_s=0.0)
    assert failsafes.check(context, estimate, position) == []


def load_truth_at_rest():
    from sitl.sim.resting import resting_state
    from sitl.sim.simulation import Simulation

    aircraft = load_aircraft("c172")
    environment = Environment(ground_alt_m=FIELD_M)
    rest = resting_state(aircraft, environment, HOME.lat_deg, HOME.lon_deg, 0.0)
    return Simulation(aircraft, environment, rest).truth()


def test_failsafe_parameters_are_validated():
    for bad in (
        dict(fs_gcs_enable=2),
        dict(fs_gcs_timeout_s=0.0),
        dict(min_alt_rel_m=-1.0),
        dict(fence_radius_m=-5.0),
        dict(fence_radius_m=300.0),  # inside the RTL loiter: RTL would breach it
        dict(fence_radius_m=math.nan),
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            replace(C172_PARAMS, **bad)
