"""The c172 takes off from KAEG's runway, flies the traffic circuit and lands: issue 5.

missions/kaeg-runway-circuit.plan (NAV_TAKEOFF toward the runway's far end to 150 m,
left-hand traffic at 300 m, a final approach fix 4 km out, NAV_LAND 300 m past the
threshold), flown on the SENSORS (seeded suite -> Estimator -> Autopilot at 250 Hz)
from rest on the runway at the threshold (sitl.sim.resting.resting_state, engine idling,
brakes on until the autopilot flies). The centreline is the line from the threshold
(the plan's home) to the take-off item's position (the far end), 40 deg true. The
world's ground-contact events give the liftoff and the touchdown, each with the
truth's sink rate. Measured figures are in the comments (seed 1); one flight of
about 520 s of simulated time, 20-30 s of wall time.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.vehicle.telemetry import landed_state
from sitl.autopilot.control.takeoff import RunwayLine
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import Command
from sitl.autopilot.mission.files import load_mission
from sitl.autopilot.modes import Mode
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft
from sitl.sim.resting import resting_state
from sitl.sim.trim import steady_engine
from sitl.sim.world import WorldConfig

PLAN = Path(__file__).resolve().parents[2] / "missions" / "kaeg-runway-circuit.plan"
RUNWAY_HEADING_DEG = 40.0  # KAEG runway 04, true (missions/README.md)
SEED = 1
MAX_FLIGHT_S = 800.0


@dataclass
class RunwayFlight:
    """What the test looks at: the loop, the centreline and truth samples (SI)."""

    loop: FlightLoop
    line: RunwayLine
    home: LocalFrame
    samples: list[tuple[float, float, float, float, float]]  # t, along, cross, height, speed
    events: list
    landed_states: list[int]  # EXTENDED_SYS_STATE's landed_state, each change once


def runway_start_config(home: LocalFrame, seed: int = SEED, **world) -> WorldConfig:
    """The c172 at rest on the runway at ``home``, heading 04, engine idling."""
    aircraft = load_aircraft("c172")
    environment = Environment(ground_alt_m=home.alt_msl_m)
    rest = resting_state(aircraft, environment, home.lat_deg, home.lon_deg, RUNWAY_HEADING_DEG)
    start = steady_engine(aircraft, environment, rest, Controls())
    return WorldConfig(aircraft=aircraft, environment=environment, start=start, seed=seed, **world)


def note_landed_state(loop: FlightLoop, states: list[int]) -> None:
    """Append EXTENDED_SYS_STATE's landed_state now to ``states`` if it changed."""
    pilot = loop.autopilot
    state = landed_state(pilot.in_air, pilot.status.phase if pilot.status is not None else None)
    if not states or states[-1] != state:
        states.append(state)


def fly_runway_circuit(**world) -> RunwayFlight:
    """The plan flown from rest at its home; ``world``: more WorldConfig fields."""
    mission = load_mission(PLAN)
    assert mission.home is not None
    home = LocalFrame(*mission.home)
    takeoff = mission.items[0]
    assert takeoff.command == Command.NAV_TAKEOFF
    line = RunwayLine(
        (0.0, 0.0), math.atan2(*reversed(home.to_ne(takeoff.lat_deg, takeoff.lon_deg)))
    )
    loop = FlightLoop(
        runway_start_config(home, **world),
        mission.items,
        home=home,
        initial_controls=Controls(brake=1.0),
    )
    samples = []
    landed_states: list[int] = []
    steps_per_sample = 25  # 10 Hz
    while loop.time_s < MAX_FLIGHT_S and loop.step():
        if loop.steps % steps_per_sample == 0:
            t = loop.truth
            ne = home.to_ne(t.lat_deg, t.lon_deg)
            samples.append(
                (
                    t.time_s,
                    line.along_m(ne),
                    line.cross_track_m(ne),
                    t.alt_msl_m - home.alt_msl_m,
                    math.hypot(*t.velocity_ned_mps[:2]),
                )
            )
            note_landed_state(loop, landed_states)
        if loop.active and not loop.autopilot.armed:
            break
    note_landed_state(loop, landed_states)  # (disarmed between two samples)
    return RunwayFlight(loop, line, home, samples, list(loop.world.events), landed_states)


@pytest.fixture(scope="module")
def flight() -> RunwayFlight:
    return fly_runway_circuit()


def sample_at(flight: RunwayFlight, time_s: float) -> tuple[float, ...]:
    """The truth sample nearest ``time_s`` [s]."""
    return min(flight.samples, key=lambda row: abs(row[0] - time_s))


def first_event(flight: RunwayFlight, kind: str):
    return next(e for e in flight.events if e.kind == kind)


def landing_touchdowns(flight: RunwayFlight) -> list:
    """The touchdowns of the landing (after its approach began): a wheel may touch
    again as the aircraft lifts off in a crosswind, and that is not the landing."""
    approach = next(e for e in flight.loop.autopilot.events if e.kind == "landing")
    return [e for e in flight.events if e.kind == "touchdown" and e.time_s > approach.time_s]


def test_every_item_is_flown_and_the_mission_ends_landed_and_disarmed(flight):
    pilot = flight.loop.autopilot
    assert flight.loop.error is None
    reached = [e.seq for e in pilot.events if e.kind == "reached"]
    assert reached == [0, 1, 2, 3, 4, 5]  # the take-off altitude, then five waypoints
    assert not [e for e in pilot.events if e.kind in ("passed", "warning")]
    assert [e.message for e in pilot.events if e.kind == "landing"] == [
        "landing: approach",
        "landing: flare",
        "landing: rollout",
        "landing: stopped",
    ]
    assert pilot.mission_complete and pilot.landed and not pilot.armed
    assert not pilot.in_air
    assert pilot.mode is Mode.AUTO  # no RTL at the end of a mission that landed
    assert [e.message for e in pilot.events if e.kind == "arm"] == ["disarmed"]


def test_runway_takeoff_holds_the_centreline(flight):
    liftoff = first_event(flight, "liftoff")
    roll = [row for row in flight.samples if row[0] <= liftoff.time_s]
    _, along, _, _, speed = sample_at(flight, liftoff.time_s)
    max_cross = max(abs(row[2]) for row in roll)
    print(f"\nliftoff at {liftoff.time_s:.1f} s, {along:.0f} m down the runway, {speed:.1f} m/s")
    print(f"  ground roll: max |centreline offset| {max_cross:.2f} m")
    assert 400.0 < along < 900.0  # measured 704 m (2255 m runway; 1779 m field, ISA)
    assert max_cross < 3.0  # measured 0.82 m
    # the climb-out stays over the extended centreline until the first turn
    climb = [row for row in flight.samples if liftoff.time_s <= row[0] <= 85.0]
    print(f"  climb-out: max |offset| {max(abs(row[2]) for row in climb):.2f} m")
    assert max(abs(row[2]) for row in climb) < 10.0


def test_landing_on_the_centreline_with_a_gentle_touchdown(flight):
    kinds = {e.kind for e in flight.events}
    assert "crash" not in kinds
    touchdowns = landing_touchdowns(flight)
    assert touchdowns and all("heavy" not in e.message for e in touchdowns)
    first = touchdowns[0]
    sink = first.numbers["sink_rate_mps"]
    _, along, cross, _, _ = sample_at(flight, first.time_s)
    print(f"\ntouchdown: {first.message}")
    print(f"  {along:.0f} m past the threshold, {cross:+.2f} m off the centreline")
    assert sink < 2.0  # issue 5: measured 0.72 m/s
    assert first.numbers["pitch_rad"] > math.radians(3.0)  # main wheels first (6.7 deg)
    assert abs(cross) < 10.0  # issue 5: measured 0.9 m
    assert max(e.numbers["sink_rate_mps"] for e in touchdowns) < 2.0
    # the rollout: on the centreline to a stop, on the runway
    stop = flight.samples[-1]
    rollout = [row for row in flight.samples if row[0] >= first.time_s]
    max_cross = max(abs(row[2]) for row in rollout)
    print(f"  rollout: stopped {stop[1]:.0f} m past the threshold, max |offset| {max_cross:.2f} m")
    assert max_cross < 10.0
    assert stop[4] < 1.0
    assert 300.0 < stop[1] < 2255.0  # past the aiming point, before the far end


def test_ground_stations_see_takeoff_in_air_landing_and_on_ground_in_turn(flight):
    # EXTENDED_SYS_STATE.landed_state, from the autopilot's phases (MAVSDK: in_air)
    assert flight.landed_states == [
        mavlink.MAV_LANDED_STATE_ON_GROUND,  # settling, brakes on
        mavlink.MAV_LANDED_STATE_TAKEOFF,  # the roll and the climb to 150 m
        mavlink.MAV_LANDED_STATE_IN_AIR,  # the circuit
        mavlink.MAV_LANDED_STATE_LANDING,  # approach, flare, rollout
        mavlink.MAV_LANDED_STATE_ON_GROUND,  # stopped, disarmed
    ]
