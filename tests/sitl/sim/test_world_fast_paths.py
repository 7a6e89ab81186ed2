"""The world's cheap paths give what the plain ones give, bit for bit.

- ``Truth`` built through its slots is the dataclass's own;
- ``Simulation.step_truth`` (the steps and the truth in one compiled call) gives the
  states and the truth of ``step`` then ``truth()`` / ``interval_truth``, also across
  a touchdown (where it falls back to more calls);
- the contact check skipped above the gear's reach loses no contact;
- ``World.advance`` reusing one interval buffer reads what fresh intervals read, and
  ``World.step`` reads the truth after a fault due at its new time;
- the turbulence's altitude and ground velocity are the State's, to the bit.
"""

import math
from dataclasses import fields, replace

import numpy as np

from sitl.environment.conditions import Environment
from sitl.model import contact
from sitl.model.layout import X_ALT
from sitl.model.state import Controls, State
from sitl.model.truth import Truth
from sitl.profile.aircraft import load_aircraft
from sitl.sim.faults import ScheduledFault
from sitl.sim.resting import resting_state
from sitl.sim.simulation import CONTACT_CLEARANCE_M, Simulation, gear_reach_m
from sitl.sim.trim import steady_engine, trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
FIELD_M = 1779.0  # KAEG [m MSL]
CRUISE = trim(C172, Environment(), alt_m=FIELD_M + 300.0, airspeed_mps=44.0)


def test_the_truth_is_the_dataclass_s_own():
    sim = Simulation(C172, Environment(ground_alt_m=FIELD_M), CRUISE.state)
    sim.step(CRUISE.controls, 3)
    truth = sim.truth()
    values = [getattr(truth, f.name) for f in fields(Truth)]
    ref = Truth(*values)  # through the frozen dataclass's __init__
    assert type(truth) is Truth
    assert truth == ref and hash(truth) == hash(ref) and repr(truth) == repr(ref)
    assert truth.ground_alt_msl_m == FIELD_M
    assert Simulation(C172, Environment(), CRUISE.state).truth().ground_alt_msl_m is None


def twins(environment: Environment, start: State) -> tuple[Simulation, Simulation]:
    return Simulation(C172, environment, start), Simulation(C172, environment, start)


def assert_same(a: Simulation, b: Simulation) -> None:
    assert a.state_array.tobytes() == b.state_array.tobytes()
    assert (a.steps, a.time_s, a.controls) == (b.steps, b.time_s, b.controls)
    assert [(t, e.message) for t, e in a.contact_events] == [
        (t, e.message) for t, e in b.contact_events
    ]


def test_step_truth_is_step_then_the_truth_bit_for_bit():
    fused, plain = twins(Environment(ground_alt_m=FIELD_M), CRUISE.state)
    turn = Controls(aileron=0.2, elevator=CRUISE.controls.elevator, throttle=0.8)
    for n in (1, 5, 3):
        truth = fused.step_truth(turn, n)
        plain.step(turn, n)
        assert_same(fused, plain)
        assert repr(truth) == repr(plain.truth())
        assert fused.truth() is truth  # (cached as truth() caches)
    fused_interval, plain_interval = fused.start_interval(), plain.start_interval()
    for n in (5, 2):
        truth = fused.step_truth(turn, n, fused_interval)
        plain.step(turn, n, plain_interval)
        assert_same(fused, plain)
        assert repr(truth) == repr(plain.interval_truth(plain_interval))
    # a restarted interval is the fresh interval of now
    fused_interval.restart(fused.steps)
    truth = fused.step_truth(turn, 5, fused_interval)
    fresh = plain.start_interval()
    plain.step(turn, 5, fresh)
    assert fused_interval.steps == fresh.steps == 5
    assert fused_interval.sums.tobytes() == fresh.sums.tobytes()
    assert repr(truth) == repr(plain.interval_truth(fresh))


def test_step_truth_across_a_touchdown_and_the_contact_check_near_the_ground():
    environment = Environment(ground_alt_m=FIELD_M)
    rest = resting_state(C172, environment, 35.1452, -106.7953, 40.0)
    dropped = replace(steady_engine(C172, environment, rest, Controls()), alt_m=rest.alt_m + 0.3)
    fused, plain = twins(environment, dropped)
    fused_interval, plain_interval = fused.start_interval(), plain.start_interval()
    for _ in range(20):  # a touchdown and the bounces after it
        truth = fused.step_truth(Controls(brake=1.0), 5, fused_interval)
        plain.step(Controls(brake=1.0), 5, plain_interval)
        assert repr(truth) == repr(plain.interval_truth(plain_interval))
    assert_same(fused, plain)
    assert [e.kind for _, e in fused.contact_events][:1] == ["touchdown"]


def test_no_gear_point_is_lower_than_the_gear_s_reach():
    a = C172.pack()
    reach = gear_reach_m(a)
    assert 1.0 < reach < 10.0  # a light aircraft's wheels and wing tips [m]
    environment = Environment(ground_alt_m=FIELD_M)
    e = environment.pack()
    rng = np.random.default_rng(3)
    lowest = math.inf
    for q in rng.normal(size=(2000, 4)):
        q /= np.linalg.norm(q)
        state = replace(CRUISE.state, quaternion=tuple(q), alt_m=FIELD_M + reach)
        x = state.to_array()
        lowest = min(lowest, float(contact.point_heights(x, a, e).min()))
    assert -1e-9 < lowest < 0.05 * reach  # the bound holds and is nearly reached
    # just above the clearance nothing is found, whatever the attitude
    x = replace(CRUISE.state, alt_m=FIELD_M + reach + CONTACT_CLEARANCE_M).to_array()
    assert x[X_ALT] > FIELD_M and contact.contact_check(x, x, a, e)[0] == contact.CONTACT_NONE


def world_config(**overrides) -> WorldConfig:
    return WorldConfig(
        aircraft=C172,
        environment=Environment(ground_alt_m=FIELD_M),
        start=CRUISE.state,
        seed=5,
        **overrides,
    )


def test_advance_reads_the_fresh_interval_of_each_batch_also_after_a_step():
    world = World(world_config())
    sim = Simulation(C172, world.simulation.environment, CRUISE.state)
    sim.set_wind(world.wind.wind_ned_mps(0.0, 0.0, 0.0, 0.0))  # (the world's: -0.0 north)
    controls = CRUISE.controls
    for k in range(6):
        if k == 3:  # a step between batches: the next interval starts after it
            world.step(controls)
            sim.step(controls)
        world.advance(controls, 5)
        interval = sim.start_interval()
        sim.step(controls, 5, interval)
        assert repr(world.sampled_truth) == repr(sim.interval_truth(interval))
        assert world.simulation.state_array.tobytes() == sim.state_array.tobytes()


def test_a_step_reads_the_truth_after_a_fault_due_at_its_new_time():
    dt = world_config().simulation.dt_s
    world = World(world_config(faults=(ScheduledFault("engine", 3 * dt),)))
    for _ in range(3):
        world.step(CRUISE.controls)
    sim = world.simulation
    assert [e.message for e in world.events] == ["fault engine injected"]
    after = Truth.of(sim.time_s, sim.state_array, sim._u, sim._a, sim.environment.pack())
    assert sim.environment.engine_failed and repr(sim.truth()) == repr(after)


def test_altitude_and_ground_velocity_are_the_state_s_to_the_bit():
    sim = Simulation(C172, Environment(), CRUISE.state)
    sim.step(Controls(aileron=0.3, elevator=-0.1, throttle=0.9), 250)  # banked, climbing
    alt, vn, ve = sim.altitude_and_ground_velocity()
    state = sim.state
    assert (alt, vn, ve) == (state.alt_m, *state.velocity_ned_mps[:2])
    assert repr((alt, vn, ve)) == repr((state.alt_m, *state.velocity_ned_mps[:2]))


def test_the_contact_check_is_skipped_only_where_no_gear_point_reaches_the_ground():
    field = Environment(ground_alt_m=FIELD_M)
    sim = Simulation(C172, field, CRUISE.state)
    assert sim._clear_alt_m == FIELD_M + gear_reach_m(C172.pack()) + CONTACT_CLEARANCE_M
    assert Simulation(C172, Environment(), CRUISE.state)._clear_alt_m == -math.inf
    sim.set_environment(Environment(ground_alt_m=FIELD_M + 100.0))  # a higher field
    assert sim._clear_alt_m == FIELD_M + 100.0 + gear_reach_m(C172.pack()) + CONTACT_CLEARANCE_M
