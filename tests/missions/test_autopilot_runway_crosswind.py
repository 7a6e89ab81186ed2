"""The KAEG take-off, circuit and landing of test_autopilot_runway.py in a crosswind.

5 m/s from 310 deg (square across runway 04 from the left) with light turbulence,
on the sensors (seed 1). Not an issue-5 figure (that one is in still air), but the
same limits hold: touchdown under 2 m/s of sink, within 10 m of the centreline.
Measured in the comments; one flight of about 490 s, 20-40 s of wall time.
"""

import pytest

from sitl.environment.wind import SteadyWind
from tests.missions.test_autopilot_runway import (
    RunwayFlight,
    first_event,
    fly_runway_circuit,
    landing_touchdowns,
    sample_at,
)


@pytest.fixture(scope="module")
def flight() -> RunwayFlight:
    return fly_runway_circuit(steady_wind=SteadyWind(5.0, 310.0), turbulence="light")


def test_crosswind_takeoff_and_landing_stay_near_the_centreline(flight):
    pilot = flight.loop.autopilot
    assert flight.loop.error is None
    assert pilot.mission_complete and pilot.landed and not pilot.armed
    liftoff = first_event(flight, "liftoff")
    roll = [row for row in flight.samples if row[0] <= liftoff.time_s]
    print(f"\nroll: max |offset| {max(abs(r[2]) for r in roll):.2f} m")
    assert max(abs(r[2]) for r in roll) < 10.0  # measured 3.4 m: weathervaning as it lifts
    touchdowns = landing_touchdowns(flight)
    assert "crash" not in {e.kind for e in flight.events}
    assert all("heavy" not in e.message for e in touchdowns)
    first = touchdowns[0]
    _, along, cross, _, _ = sample_at(flight, first.time_s)
    rollout = [row for row in flight.samples if row[0] >= first.time_s]
    print(f"touchdown: {first.message}; {along:.0f} m past the threshold, {cross:+.2f} m off")
    print(f"rollout: max |offset| {max(abs(r[2]) for r in rollout):.2f} m")
    assert first.numbers["sink_rate_mps"] < 2.0  # measured 1.11 m/s
    assert abs(cross) < 10.0  # measured 0.74 m
    assert max(abs(r[2]) for r in rollout) < 10.0  # measured 1.64 m
