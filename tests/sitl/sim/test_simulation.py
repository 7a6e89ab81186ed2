"""The step recipe's guards: controls validated and clipped, departures caught."""

import math

import numpy as np
import pytest

from sitl.environment.conditions import Environment
from sitl.model.state import Controls
from sitl.profile.aircraft import ModelOptions, load_aircraft
from sitl.sim.simulation import (
    CrashError,
    InvalidControlsError,
    NonFiniteStateError,
    Simulation,
    SimulationConfig,
)
from sitl.sim.trim import trim

C172 = load_aircraft("c172")
ENV = Environment()


@pytest.fixture
def cruise() -> Simulation:
    t = trim(C172, ENV, alt_m=1000.0, airspeed_mps=44.0)
    sim = Simulation(C172, ENV, t.state)
    sim.cruise_controls = t.controls  # type: ignore[attr-defined]
    return sim


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["aileron", "elevator", "rudder", "throttle"])
def test_non_finite_controls_are_refused_and_nothing_is_integrated(cruise, name, bad):
    before = cruise.state_array
    with pytest.raises(InvalidControlsError, match=f"refused: {name}={bad}$"):
        cruise.step(Controls(**{name: bad}))
    assert cruise.state_array.tobytes() == before.tobytes()
    assert cruise.steps == 0
    cruise.step(cruise.cruise_controls)  # and the simulation goes on
    assert cruise.steps == 1


def test_controls_are_clipped_to_their_ranges(cruise):
    cruise.step(Controls(aileron=3.0, elevator=-7.0, rudder=0.5, throttle=1.5))
    assert cruise.controls == Controls(aileron=1.0, elevator=-1.0, rudder=0.5, throttle=1.0)
    cruise.step(Controls(throttle=-0.5))
    assert cruise.controls.throttle == 0.0


def test_trimmed_cruise_holds_with_rk4_at_250_hz(cruise):
    cruise.step(cruise.cruise_controls, n=250 * 60)
    assert cruise.time_s == pytest.approx(60.0)
    assert cruise.state.alt_m == pytest.approx(1000.0, abs=0.05)
    assert cruise.outputs()[0] == pytest.approx(44.0, abs=1e-3)


def test_a_departure_names_its_time_and_keeps_the_last_finite_state():
    book = load_aircraft("book-c172")
    env = Environment.book()
    t = trim(book, env, alt_m=1000.0, airspeed_mps=44.0)
    config = SimulationConfig(dt_s=0.1, integrator="euler", options=ModelOptions(damping=False))
    sim = Simulation(book, env, t.state, config)
    kicked = Controls(rudder=0.2, throttle=t.controls.throttle, elevator=t.controls.elevator)
    with pytest.raises(NonFiniteStateError) as raised:
        sim.step(kicked, n=1000)
    assert 5.0 < raised.value.time_s < 60.0
    assert raised.value.time_s == pytest.approx(sim.time_s + 0.1)
    assert np.all(np.isfinite(sim.state_array))


def test_config_refuses_nonsense():
    with pytest.raises(ValueError, match="dt_s"):
        SimulationConfig(dt_s=0.0)
    with pytest.raises(ValueError, match="dt_s"):
        SimulationConfig(dt_s=math.nan)
    with pytest.raises(ValueError, match="integrator"):
        SimulationConfig(integrator="leapfrog")


def test_ground_contact_needs_rk4_at_a_short_step():
    field = Environment(ground_alt_m=0.0)
    start = trim(C172, ENV, alt_m=500.0, airspeed_mps=44.0).state
    with pytest.raises(ValueError, match="ground contact needs the rk4 integrator"):
        Simulation(C172, field, start, SimulationConfig(dt_s=0.1, integrator="euler"))
    with pytest.raises(ValueError, match="ground contact needs"):
        Simulation(C172, field, start, SimulationConfig(dt_s=0.02))
    Simulation(C172, field, start)  # RK4 at 4 ms is fine
    Simulation(C172, ENV, start, SimulationConfig(dt_s=0.1, integrator="euler"))  # no ground


def test_a_crash_ends_the_flight():
    field = Environment(ground_alt_m=0.0)
    t = trim(C172, ENV, alt_m=30.0, airspeed_mps=44.0)
    sim = Simulation(C172, field, t.state)
    dive = Controls(elevator=-1.0, throttle=1.0)
    with pytest.raises(CrashError, match="crash at t = ") as raised:
        sim.step(dive, n=250 * 30)
    assert raised.value.event.crash
    assert raised.value.time_s == pytest.approx(sim.time_s)
    assert sim.contact_events[-1][1] is raised.value.event
    with pytest.raises(CrashError):  # and it stays over
        sim.step(dive)
