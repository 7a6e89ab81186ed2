"""The rigid body: free fall, steady and torque-free rotation, energy conservation.

The aircraft is book-c172 with every aerodynamic coefficient, the thrust and the
rate damping set to zero: only gravity acts (at the CG), so the motion has exact
analytic answers and exact conservation laws. The world is the book's (constant
g = 9.81 m/s^2, constant sea-level air); RK4 at the SITL step of 4 ms.
"""

import math
from dataclasses import fields, replace

import numpy as np
import pytest

from sitl import frames
from sitl.constants import BOOK_GRAVITY_MPS2
from sitl.environment.conditions import Environment
from sitl.model import dynamics, rigid_body
from sitl.model.layout import X_ALT, X_P, X_Q0, X_Q3, X_R, X_U, X_W
from sitl.model.state import Controls, State
from sitl.profile.aircraft import Aerodynamics, AircraftProfile, Damping, Stall, load_aircraft
from sitl.sim.simulation import Simulation, SimulationConfig

G = BOOK_GRAVITY_MPS2
DT_S = 0.004
IXZ = 150.0  # [kg m^2], a product of inertia of the size a light aircraft has


def _inert(ixz: float = 0.0) -> AircraftProfile:
    """book-c172 with no aerodynamics, thrust or damping (and inertia product ixz)."""
    base = load_aircraft("book-c172")
    return replace(
        base,
        aerodynamics=Aerodynamics(**{f.name: 0.0 for f in fields(Aerodynamics)}),
        propulsion=replace(base.propulsion, static_thrust=0.0),
        damping=Damping(k_p=0.0, k_q=0.0, k_r=0.0),
        stall=Stall(alpha=0.0),  # flat-plate lift past a stall would not be zero
        mass=replace(base.mass, ixz=ixz),
    )


def _inertia(aircraft: AircraftProfile) -> np.ndarray:
    """The full inertia matrix in body axes (the book's sign of Ixz)."""
    m = aircraft.mass
    return np.array([[m.ixx, 0.0, -m.ixz], [0.0, m.iyy, 0.0], [-m.ixz, 0.0, m.izz]])


def _state(
    *,
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0),
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0),
    alt_m: float = 3000.0,
) -> State:
    return State(
        u_mps=velocity[0],
        v_mps=velocity[1],
        w_mps=velocity[2],
        p_radps=rates[0],
        q_radps=rates[1],
        r_radps=rates[2],
        quaternion=frames.euler_to_quaternion(*euler),
        north_m=0.0,
        east_m=0.0,
        lat_rad=math.radians(47.0),
        lon_rad=math.radians(8.0),
        alt_m=alt_m,
    )


def _simulation(aircraft: AircraftProfile, initial: State) -> Simulation:
    return Simulation(aircraft, Environment.book(), initial, SimulationConfig(dt_s=DT_S))


def _dcm(x: np.ndarray) -> np.ndarray:
    return np.array(frames.quaternion_to_dcm(*x[X_Q0 : X_Q3 + 1])).reshape(3, 3)


def test_inert_profile_feels_only_gravity() -> None:
    """The premise of this module: full controls, yet only gravity acts on the aircraft."""
    aircraft = _inert(IXZ)
    x = _state(velocity=(40.0, -3.0, 5.0), rates=(0.2, 0.1, -0.3), euler=(0.3, 0.2, 1.0))
    x = x.to_array()
    u = Controls(aileron=1.0, elevator=1.0, rudder=-1.0, throttle=1.0).to_array()
    xdot = dynamics.derivatives(x, u, aircraft.pack(), Environment.book().pack())
    inertia = _inertia(aircraft)
    v, w = x[X_U : X_W + 1], x[X_P : X_R + 1]
    v_dot = -np.cross(w, v) + _dcm(x).T @ np.array([0.0, 0.0, G])
    w_dot = np.linalg.solve(inertia, -np.cross(w, inertia @ w))
    np.testing.assert_allclose(xdot[X_U : X_W + 1], v_dot, rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(xdot[X_P : X_R + 1], w_dot, rtol=0.0, atol=1e-15)


# --- (a) free fall -----------------------------------------------------------------


@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.5, -0.3, 2.0), (-2.8, 1.2, -1.0)])
def test_free_fall_from_rest(euler: tuple[float, float, float]) -> None:
    t = 10.0
    sim = _simulation(_inert(), _state(euler=euler, alt_m=3000.0))
    sim.step(Controls(), n=round(t / DT_S))
    state = sim.state
    assert sim.time_s == pytest.approx(t, rel=1e-15)
    vn, ve, vd = state.velocity_ned_mps
    # RK4 is exact on a constant acceleration: only rounding is left
    assert vd == pytest.approx(G * t, rel=1e-12)  # 98.1 m/s
    assert abs(vn) < 1e-11
    assert abs(ve) < 1e-11
    assert 3000.0 - state.alt_m == pytest.approx(0.5 * G * t * t, rel=1e-12)  # 490.5 m
    assert state.north_m == pytest.approx(0.0, abs=1e-9)
    assert state.east_m == pytest.approx(0.0, abs=1e-9)
    # no torque: the attitude stays where it was
    assert (state.p_radps, state.q_radps, state.r_radps) == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(
        _dcm(state.to_array()), _dcm(_state(euler=euler).to_array()), rtol=0.0, atol=1e-15
    )


# --- (b) steady rotation about a principal axis ----------------------------------------


@pytest.mark.parametrize(("axis", "rate"), [(0, 0.5), (1, 0.15), (2, -0.4)])
def test_rotation_about_a_principal_axis_is_steady(axis: int, rate: float) -> None:
    t = 10.0
    rates = [0.0, 0.0, 0.0]
    rates[axis] = rate
    sim = _simulation(_inert(ixz=0.0), _state(rates=tuple(rates)))
    sim.step(Controls(), n=round(t / DT_S))
    state = sim.state
    np.testing.assert_array_equal((state.p_radps, state.q_radps, state.r_radps), rates)
    # from level flight north: roll, pitch or heading advance by rate * t, the others stay
    expected = [0.0, 0.0, 0.0]
    expected[axis] = rate * t
    error = (np.array(state.euler_rad) - expected + math.pi) % (2.0 * math.pi) - math.pi
    np.testing.assert_allclose(error, 0.0, rtol=0.0, atol=1e-10)


@pytest.mark.parametrize(("axis", "rate"), [(0, 0.7), (1, -1.3), (2, 2.0)])
def test_principal_axis_rate_needs_no_moment(axis: int, rate: float) -> None:
    aircraft = _inert(ixz=0.0)
    m = aircraft.mass
    w = [0.0, 0.0, 0.0]
    w[axis] = rate
    out = rigid_body.accelerations(
        m.mass, m.ixx, m.iyy, m.izz, m.ixz, 0.0, 0.0, 0.0, *w, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0,
    )  # fmt: skip
    assert out[3:] == (0.0, 0.0, 0.0)


def test_roll_rate_with_ixz_needs_a_pitching_moment() -> None:
    """With Ixz != 0, body x is no principal axis: a pure P drives Q' = -Ixz P^2 / Iyy."""
    m = _inert(ixz=IXZ).mass
    p = 0.7
    out = rigid_body.accelerations(
        m.mass, m.ixx, m.iyy, m.izz, m.ixz, 0.0, 0.0, 0.0, p, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    )  # fmt: skip
    assert out[3] == 0.0
    assert out[4] == pytest.approx(-IXZ * p * p / m.iyy, rel=1e-15)
    assert out[5] == 0.0


# --- (c) torque-free motion with Ixz != 0 --------------------------------------------


def test_torque_free_motion_conserves_angular_momentum_and_energy() -> None:
    aircraft = _inert(ixz=IXZ)
    inertia = _inertia(aircraft)
    sim = _simulation(aircraft, _state(rates=(0.6, -0.4, 0.9), euler=(0.4, -0.3, 2.0)))

    def invariants(x: np.ndarray) -> tuple[np.ndarray, float]:
        w = x[X_P : X_R + 1]
        return _dcm(x) @ (inertia @ w), 0.5 * float(w @ inertia @ w)

    h0, t0 = invariants(sim.state_array)
    worst_h = worst_t = 0.0
    rates_moved = 0.0
    for _ in range(40):  # 20 s in 0.5 s chunks
        sim.step(Controls(), n=125)
        x = sim.state_array
        h, t = invariants(x)
        worst_h = max(worst_h, float(np.linalg.norm(h - h0) / np.linalg.norm(h0)))
        worst_t = max(worst_t, abs(t - t0) / t0)
        rates_moved = max(rates_moved, float(np.abs(x[X_P : X_R + 1] - (0.6, -0.4, 0.9)).max()))
    assert sim.time_s == pytest.approx(20.0)
    assert rates_moved > 0.1  # the body rates do change (the motion is not trivial)...
    assert worst_h < 1e-9  # ...but H in NED (measured: 3e-12)
    assert worst_t < 1e-9  # and the rotational energy (measured: 7e-14) do not


def test_rate_accelerations_solve_the_full_euler_equations() -> None:
    """P' and R' are coupled through Ixz: compare with I w' = M - w x I w, solved by numpy."""
    rng = np.random.default_rng(2016)
    for ixz in (0.0, IXZ, -300.0):
        aircraft = _inert(ixz=ixz)
        m = aircraft.mass
        inertia = _inertia(aircraft)
        for _ in range(50):
            v = rng.uniform(-50.0, 50.0, 3)
            w = rng.uniform(-2.0, 2.0, 3)
            g_body = rng.uniform(-G, G, 3)
            force = rng.uniform(-5000.0, 5000.0, 3)
            moment = rng.uniform(-3000.0, 3000.0, 3)
            out = np.array(
                rigid_body.accelerations(
                    m.mass, m.ixx, m.iyy, m.izz, m.ixz, *v, *w, *g_body, *force, *moment
                )
            )
            v_dot = -np.cross(w, v) + g_body + force / m.mass
            w_dot = np.linalg.solve(inertia, moment - np.cross(w, inertia @ w))
            np.testing.assert_allclose(out[:3], v_dot, rtol=1e-13, atol=1e-12)
            np.testing.assert_allclose(out[3:], w_dot, rtol=1e-12, atol=1e-13)


# --- (d) energy of a thrown body --------------------------------------------------------


def test_thrown_body_conserves_mechanical_energy() -> None:
    aircraft = _inert(ixz=IXZ)
    inertia = _inertia(aircraft)
    mass = aircraft.mass.mass
    initial = _state(
        velocity=(30.0, 5.0, -10.0), rates=(0.3, 0.2, -0.5), euler=(0.2, 0.4, -1.0), alt_m=3000.0
    )
    sim = _simulation(aircraft, initial)

    def energies(x: np.ndarray) -> tuple[float, float, float]:
        v, w = x[X_U : X_W + 1], x[X_P : X_R + 1]
        translation = 0.5 * mass * float(v @ v)
        rotation = 0.5 * float(w @ inertia @ w)
        return translation, rotation, mass * G * float(x[X_ALT])

    e0 = sum(energies(sim.state_array))
    worst = 0.0
    kinetic_max = 0.0
    for _ in range(40):  # 20 s
        sim.step(Controls(), n=125)
        translation, rotation, potential = energies(sim.state_array)
        worst = max(worst, abs(translation + rotation + potential - e0))
        kinetic_max = max(kinetic_max, translation + rotation)
    state = sim.state
    # it rose and fell 1.5 km below the start: ~17 MJ went from potential to kinetic
    assert initial.alt_m - state.alt_m > 1000.0
    # conserved to rounding against the kinetic energy (measured: 9e-14)
    assert worst / kinetic_max < 1e-10
