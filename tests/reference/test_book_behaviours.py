"""The eight behaviours the book reports (docs/MODEL.md), shown by book-c172 with the book's
settings: forward Euler at dt = 0.1 s, constant sea-level air, the book's sphere."""

import dataclasses
import math

import numpy as np
import pytest

from sitl import frames
from sitl.environment.conditions import Environment
from sitl.model.layout import X_ALT, X_LAT, X_NORTH, X_P, X_Q
from sitl.model.outputs import O_AIRSPEED, O_BETA, O_HEADING, O_PITCH, O_ROLL, O_VD
from sitl.model.state import Controls
from sitl.profile.aircraft import ModelOptions, load_aircraft
from sitl.sim.simulation import BOOK_DT_S, NonFiniteStateError, Simulation, SimulationConfig
from sitl.sim.trim import Trim, trim

BOOK = load_aircraft("book-c172")
ENV = Environment.book()
START = {"airspeed_mps": 44.0, "alt_m": 1000.0, "lat_deg": 35.0, "lon_deg": -106.6}


@pytest.fixture(scope="module")
def level() -> Trim:
    return trim(BOOK, ENV, **START)


def fly(start, controls_at, seconds: float, damping: bool = True):
    """Fly with forward Euler at the book's dt; returns (times, states, outputs) arrays
    up to the end or to a departure, and whether the model departed."""
    config = SimulationConfig(
        dt_s=BOOK_DT_S, integrator="euler", options=ModelOptions(damping=damping)
    )
    sim = Simulation(BOOK, ENV, start, config)
    times, states, outputs = [0.0], [sim.state_array], [sim.outputs()]
    departed = False
    for _ in range(round(seconds / BOOK_DT_S)):
        try:
            sim.step(controls_at(sim.time_s))
        except NonFiniteStateError:
            departed = True
            break
        times.append(sim.time_s)
        states.append(sim.state_array)
        outputs.append(sim.outputs())
    return np.array(times), np.array(states), np.array(outputs), departed


def after(t0: float, base: Controls, **change: float):
    """Controls that switch from ``base`` to ``base`` with ``change`` at time t0 [s]."""
    changed = dataclasses.replace(base, **change)
    return lambda t: changed if t >= t0 - 1e-9 else base


def sign_changes(values: np.ndarray, threshold: float) -> int:
    """How often a signal crosses zero, ignoring wiggles smaller than ``threshold``."""
    significant = values[np.abs(values) > threshold]
    return int(np.count_nonzero(np.diff(np.sign(significant)) != 0))


def test_1_straight_and_level_holds(level):
    # lift equals weight at 44 m/s with zero inputs and thrust = drag
    qbar_s = 0.5 * 1.225 * 44.0**2 * BOOK.geometry.wing_area
    lift = BOOK.aerodynamics.lift_0 * qbar_s
    weight = BOOK.mass.mass * 9.81
    assert lift == pytest.approx(weight, rel=1e-4)
    assert abs(level.alpha_rad) < 1e-3
    assert abs(level.controls.elevator) < 1e-2
    thrust = level.controls.throttle * BOOK.propulsion.static_thrust
    assert thrust == pytest.approx(BOOK.aerodynamics.drag_0 * qbar_s, rel=1e-3)

    _, x, o, departed = fly(level.state, lambda t: level.controls, 60.0)
    assert not departed
    assert np.max(np.abs(x[:, X_P : X_Q + 2])) < 1e-6  # all rates stay zero
    assert np.max(np.abs(x[:, X_ALT] - 1000.0)) < 0.01  # altitude holds
    assert np.max(np.abs(o[:, O_ROLL])) < 1e-9
    assert np.max(np.abs(o[:, O_HEADING])) < 1e-9  # flies north
    assert o[-1, O_AIRSPEED] == pytest.approx(44.0, abs=1e-3)


def test_2_undamped_rudder_dutch_roll_grows_and_flips(level):
    t, x, o, departed = fly(level.state, after(1.0, level.controls, rudder=0.2), 60.0, False)
    roll = np.degrees(o[:, O_ROLL])
    roll_rate = x[:, X_P]
    assert np.max(roll[t < 5.0]) > 5.0  # rolls right first (the sideslip builds)
    assert sign_changes(roll_rate, 1e-3) >= 6  # right, then left, then back, again and again
    # the swings grow until the aircraft goes over: past 90 deg of roll, or the state departs
    assert departed or np.max(np.abs(roll)) > 90.0
    first = np.max(np.abs(roll_rate[t < 5.0]))
    last = np.max(np.abs(roll_rate[-20:]))
    assert last > 5.0 * first


def test_3_undamped_elevator_pitch_oscillates(level):
    t, x, o, _departed = fly(level.state, after(1.0, level.controls, elevator=0.1), 12.0, False)
    pitch = np.degrees(o[:, O_PITCH])
    assert pitch[t <= 2.0].max() > 2.0  # the nose comes up first ...
    assert sign_changes(x[:, X_Q], 1e-3) >= 4  # ... then down, and again: it repeats
    swings = np.abs(x[:, X_Q])
    assert swings[(t > 8.0)].max() > 2.0 * swings[(t < 4.0)].max()  # and grows undamped


def test_4_damping_subdues_both_motions(level):
    for control, value in (("rudder", 0.2), ("elevator", 0.1)):
        t, x, o, departed = fly(level.state, after(1.0, level.controls, **{control: value}), 60.0)
        assert not departed
        # the oscillation (peak-to-peak of the rates) dies out; a steady turn may remain
        rates = x[:, X_P : X_Q + 2]
        early = np.ptp(rates[(t > 1.0) & (t < 6.0)], axis=0).max()
        late = np.ptp(rates[t > 50.0], axis=0).max()
        assert late < 0.05 * early, control
        assert np.max(np.abs(np.degrees(o[:, O_ROLL]))) < 10.0


def test_5_rudder_rolls_left_first_then_right(level):
    t, _x, o, _ = fly(level.state, after(1.0, level.controls, rudder=0.2), 10.0)
    roll = np.degrees(o[:, O_ROLL])
    dip = roll[(t > 1.0) & (t < 1.8)]
    assert dip.min() < -0.01  # C_ldR rolls it slightly left at first
    assert roll[t > 3.0].min() > 0.5  # then C_lbeta with the growing sideslip rolls it right
    assert np.all(o[(t > 1.5) & (t < 5.0), O_BETA] < 0.0)  # nose right of the wind


def test_6_throttle_cut_drops_the_nose(level):
    t, x, o, _ = fly(level.state, after(0.0, level.controls, throttle=0.0), 20.0)
    pitch = np.degrees(o[:, O_PITCH])
    assert pitch[t < 3.0].min() < -1.5
    assert pitch.min() < -15.0  # into a dive
    assert o[t > 5.0, O_VD].min() > 5.0  # descending
    assert x[-1, X_ALT] < 900.0


def test_7_no_inputs_keeps_wings_level_and_stops_turning(level):
    roll0 = math.radians(5.0)
    q = frames.euler_to_quaternion(roll0, level.alpha_rad, 0.0)
    start = dataclasses.replace(level.state, quaternion=q)
    t, _x, o, _ = fly(start, lambda _: level.controls, 120.0)
    roll = np.degrees(o[:, O_ROLL])
    heading = np.degrees(o[:, O_HEADING])
    assert abs(roll[t > 60.0]).max() < 0.05  # the dihedral brings the wings back level
    turn_late = np.ptp(heading[t > 60.0])
    assert turn_late < 0.05  # and once level it does not turn
    # without the disturbance nothing happens at all
    _, _, o2, _ = fly(level.state, lambda _: level.controls, 60.0)
    assert np.abs(o2[:, [O_ROLL, O_HEADING]]).max() < 1e-9


def test_8_a_degree_of_latitude_is_about_111_km(level):
    # at 44 m/s, 111 km takes 2527 s: fly 10 minutes and scale
    _, x, _, _ = fly(level.state, lambda _: level.controls, 600.0)
    dlat_deg = math.degrees(x[-1, X_LAT] - x[0, X_LAT])
    metres_per_degree = x[-1, X_NORTH] / dlat_deg
    assert metres_per_degree == pytest.approx(2 * math.pi * (6_360_000.0 + 1000.0) / 360, rel=1e-6)
    assert metres_per_degree == pytest.approx(111_000.0, rel=0.005)
