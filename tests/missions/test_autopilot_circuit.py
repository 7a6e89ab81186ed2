"""The built-in autopilot flies the c172 round a 20 km circuit near Albuquerque and
returns to launch: the book's scenario (an inexpensive autopilot flying the Cessna
model on its own), on ground truth (the sensor estimator is tested elsewhere).

Air start trimmed 1000 m above a flat field, a closed pentagon of five 4 km legs,
then RTL and a loiter over home. Each step: Estimate.from_truth -> Autopilot.update
-> World.step, at the simulator's 250 Hz (about 190 k steps, 12-15 s of wall time)."""

import math
import time

import numpy as np
import pytest

from sitl.autopilot.autopilot import Autopilot
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import C172_PARAMS
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.model.outputs import O_ALPHA
from sitl.profile.aircraft import load_aircraft
from sitl.sim.simulation import SITL_DT_S
from sitl.sim.trim import trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
FIELD_ELEVATION_M = 1632.0  # Albuquerque Sunport (KABQ), 5355 ft
HOME = LocalFrame(35.0844, -106.6504, FIELD_ELEVATION_M)
ALT_REL_M = 1000.0
LEG_M = 4000.0
CIRCUMRADIUS_M = LEG_M / (2.0 * math.sin(math.pi / 5.0))  # a regular pentagon of 4 km sides
FLIGHT_S = 750.0
# Capture: within 5 m of the leg and the L1 angle under 3 deg (on the track, along it).
CAPTURE_CROSS_TRACK_M = 5.0
CAPTURE_NU_RAD = math.radians(3.0)


def circuit() -> list[MissionItem]:
    corners = [
        HOME.to_geodetic(
            CIRCUMRADIUS_M * math.cos(2.0 * math.pi * k / 5.0),
            CIRCUMRADIUS_M * math.sin(2.0 * math.pi * k / 5.0),
        )
        for k in range(5)
    ]
    closed = [*corners, corners[0]]
    return [MissionItem.waypoint(lat, lon, ALT_REL_M) for lat, lon in closed] + [
        MissionItem(Command.NAV_RETURN_TO_LAUNCH)
    ]


def fly_circuit():
    """Fly the circuit: the autopilot, the log rows (columns below) and the wall time [s]."""
    env = Environment(ground_alt_m=FIELD_ELEVATION_M)
    cruise = trim(
        C172,
        Environment(),
        alt_m=FIELD_ELEVATION_M + ALT_REL_M,
        airspeed_mps=50.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    world = World(WorldConfig(aircraft=C172, environment=env, start=cruise.state, sensors=None))
    pilot = Autopilot(C172_PARAMS, circuit(), HOME)
    rows = []
    start = time.perf_counter()
    for _ in range(round(FLIGHT_S / SITL_DT_S)):
        estimate = Estimate.from_truth(world.simulation.truth())
        controls = pilot.update(estimate, SITL_DT_S)
        status = pilot.status
        north, east = HOME.to_ne(estimate.lat_deg, estimate.lon_deg)
        rows.append(
            (
                estimate.time_s,
                int(status.mode),
                -1 if status.target is None or status.target.seq is None else status.target.seq,
                status.guidance.cross_track_m,
                status.guidance.nu_rad,
                status.guidance.phase == "circle",
                estimate.alt_msl_m - FIELD_ELEVATION_M,
                status.alt_cmd_rel_m,
                estimate.airspeed_mps,
                status.airspeed_cmd_mps,
                world.simulation.outputs()[O_ALPHA],
                math.hypot(north, east),
            )
        )
        world.step(controls)
    wall_s = time.perf_counter() - start
    log = np.array(rows)
    return pilot, log, wall_s


@pytest.fixture(scope="module")
def flight():
    return fly_circuit()


T, MODE, SEQ, XTRACK, NU, CIRCLE, ALT, ALT_CMD, SPEED, SPEED_CMD, ALPHA, RANGE = range(12)


def test_every_waypoint_is_reached_within_its_acceptance_radius(flight):
    pilot, _, _ = flight
    reached = [e for e in pilot.events if e.kind == "reached"]
    assert [e.seq for e in reached][:6] == [0, 1, 2, 3, 4, 5]
    for event in reached[:6]:
        assert event.numbers["distance_m"] <= C172_PARAMS.acceptance_radius_m
    assert not [e for e in pilot.events if e.kind in ("passed", "warning")]


def legs_after_capture(log):
    """Per leg 1..5 (the five sides): the rows from capture to the waypoint."""
    legs = {}
    for seq in range(1, 6):
        leg = log[(log[:, SEQ] == seq) & (log[:, MODE] == Mode.AUTO)]
        captured = (np.abs(leg[:, XTRACK]) < CAPTURE_CROSS_TRACK_M) & (
            np.abs(leg[:, NU]) < CAPTURE_NU_RAD
        )
        assert captured.any(), f"leg {seq} never captured"
        legs[seq] = leg[np.argmax(captured) :]
    return legs


def test_cross_track_error_on_the_straight_legs(flight):
    _, log, _ = flight
    for seq, leg in legs_after_capture(log).items():
        rms = math.sqrt(np.mean(leg[:, XTRACK] ** 2))
        assert rms < 15.0, f"leg {seq}: RMS cross-track {rms:.1f} m"
        assert len(leg) * SITL_DT_S > 40.0  # most of the 80 s leg is tracked


def test_altitude_and_airspeed_hold_through_the_whole_flight(flight):
    _, log, _ = flight
    after_start = log[log[:, T] > 1.0]  # turns included, not only the straight legs
    assert np.abs(after_start[:, ALT] - after_start[:, ALT_CMD]).max() < 15.0
    assert np.abs(after_start[:, SPEED] - after_start[:, SPEED_CMD]).max() < 3.0
    assert log[:, ALPHA].max() < C172.stall.alpha  # never near the stall


def test_return_to_launch_and_loiter_over_home(flight):
    pilot, log, _ = flight
    modes = [e.message for e in pilot.events if e.kind == "mode"]
    assert any("AUTO -> RTL" in m for m in modes)
    rtl = log[log[:, MODE] == Mode.RTL]
    on_circle = rtl[rtl[:, CIRCLE] == 1.0]
    assert len(on_circle) > 0
    # one circle (2 pi r / V ~ 63 s) after joining it, the aircraft stays on it
    settled = on_circle[on_circle[:, T] > on_circle[0, T] + 30.0]
    assert settled[-1, T] - settled[0, T] > 100.0  # more than one and a half turns checked
    radius = C172_PARAMS.loiter_radius_m
    assert np.abs(settled[:, RANGE] - radius).max() < 30.0
