"""Order of convergence of the integrators: RK4 at 4th order, forward Euler at 1st.

Measured on the real aircraft (book-c172 from level trim with an elevator, aileron
and rudder step: a smooth 4 s manoeuvre against a much finer RK4 reference) and on
the bare integrators with a harmonic oscillator whose exact solution is known.
"""

import math
from dataclasses import replace

import numba
import numpy as np
import pytest

from sitl.environment.conditions import Environment
from sitl.model import integrators
from sitl.profile.aircraft import load_aircraft
from sitl.sim import simulation
from sitl.sim.trim import trim

MANOEUVRE_S = 4.0


@pytest.fixture(scope="module")
def manoeuvre() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x0, u, a, e): trimmed level flight at 44 m/s, then all three surfaces deflected."""
    aircraft = load_aircraft("book-c172")
    environment = Environment.book()
    level = trim(aircraft, environment, airspeed_mps=44.0, alt_m=1000.0)
    controls = replace(level.controls, elevator=0.3, aileron=0.1, rudder=0.1)
    return level.state.to_array(), controls.to_array(), aircraft.pack(), environment.pack()


def _fly(
    method: int, dt: float, case: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
) -> np.ndarray:
    x0, u, a, e = case
    n = round(MANOEUVRE_S / dt)
    assert n * dt == pytest.approx(MANOEUVRE_S, rel=1e-12)
    return simulation.advance_many(method, x0, u, a, e, dt, n)


def _observed_orders(errors: list[float]) -> np.ndarray:
    """log2 of the error ratio of each halving of the step."""
    e = np.array(errors)
    return np.log2(e[:-1] / e[1:])


@pytest.mark.parametrize(
    ("method", "steps", "low", "high"),
    [
        # measured 4.07, 4.04, 4.02 (errors 3.7e-6 ... 8.3e-10)
        (integrators.INTEGRATOR_RK4, (0.04, 0.02, 0.01, 0.005), 3.7, 4.3),
        # measured 1.000, 1.000, 1.000 (errors 8.1e-3 ... 1.0e-3)
        (integrators.INTEGRATOR_EULER, (0.004, 0.002, 0.001, 0.0005), 0.8, 1.2),
    ],
    ids=["rk4", "euler"],
)
def test_order_of_convergence_on_the_aircraft(
    manoeuvre: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    method: int,
    steps: tuple[float, ...],
    low: float,
    high: float,
) -> None:
    reference = _fly(integrators.INTEGRATOR_RK4, MANOEUVRE_S / 6400, manoeuvre)
    x0 = manoeuvre[0]
    # the manoeuvre is no trivial one: the attitude and the rates really move
    assert np.abs(reference[3:6]).max() > 0.01
    assert np.abs(reference[6:10] - x0[6:10]).max() > 0.01
    errors = [float(np.abs(_fly(method, dt, manoeuvre) - reference).max()) for dt in steps]
    assert min(errors) > 1e-11  # well above the reference's own error and rounding
    orders = _observed_orders(errors)
    assert np.all(orders > low), orders
    assert np.all(orders < high), orders


@numba.njit
def _oscillator(x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """x'' = -omega^2 x (omega = a[0]) as a first-order system (x, x')."""
    out = np.empty(2)
    out[0] = x[1]
    out[1] = -a[0] * a[0] * x[0]
    return out


@pytest.mark.parametrize(
    ("step", "dts", "low", "high"),
    [
        (integrators.rk4, (0.1, 0.05, 0.025, 0.0125), 3.7, 4.3),
        (integrators.euler, (0.01, 0.005, 0.0025, 0.00125), 0.8, 1.2),
    ],
    ids=["rk4", "euler"],
)
def test_order_of_convergence_on_a_harmonic_oscillator(
    step: object, dts: tuple[float, ...], low: float, high: float
) -> None:
    omega, t_end = 2.0, 3.0
    a = np.array([omega])
    u = np.zeros(1)
    e = np.zeros(1)
    exact = np.array([math.cos(omega * t_end), -omega * math.sin(omega * t_end)])
    errors = []
    for dt in dts:
        x = np.array([1.0, 0.0])
        for _ in range(round(t_end / dt)):
            x = step(_oscillator, x, u, a, e, dt)  # type: ignore[operator]
        errors.append(float(np.abs(x - exact).max()))
    orders = _observed_orders(errors)
    assert np.all(orders > low), orders
    assert np.all(orders < high), orders


def test_one_step_of_each_integrator_by_hand() -> None:
    """On x' = A x, Euler is (I + hA) x and RK4 the Taylor sum of exp(hA) x to h^4."""
    u = np.zeros(1)
    e = np.zeros(1)
    a = np.array([1.0])  # omega = 1: A^2 = -I
    x = np.array([1.0, 0.0])
    h = 0.1
    y = integrators.euler(_oscillator, x, u, a, e, h)
    np.testing.assert_allclose(y, [1.0, -h], rtol=0.0, atol=1e-17)
    y = integrators.rk4(_oscillator, x, u, a, e, h)
    np.testing.assert_allclose(y, [1.0 - h**2 / 2 + h**4 / 24, -h + h**3 / 6], rtol=0.0, atol=1e-16)
    assert x.tolist() == [1.0, 0.0]  # the input state is left untouched
