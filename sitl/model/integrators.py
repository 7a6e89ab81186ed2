"""Fixed-step integrators over a derivative function f(x, u, a, e) -> x'.

- Forward Euler: the book's (it loops in real time with dt = 0.1 s).
- Classic 4th-order Runge-Kutta: the SITL default (dt = 4 ms, 250 Hz).
Controls, aircraft and environment are held constant across a step (zero-order
hold), as an autopilot's outputs are.
"""

from collections.abc import Callable

import numpy as np

from sitl.compile.jit import kernel

INTEGRATOR_EULER = 0
INTEGRATOR_RK4 = 1
INTEGRATORS = {"euler": INTEGRATOR_EULER, "rk4": INTEGRATOR_RK4}

Derivative = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@kernel
def euler(
    f: Derivative, x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray, dt: float
) -> np.ndarray:
    """One forward-Euler step of length dt [s]: x + dt f(x)."""
    x_next: np.ndarray = x + dt * f(x, u, a, e)
    return x_next


@kernel
def rk4(
    f: Derivative, x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray, dt: float
) -> np.ndarray:
    """One classic Runge-Kutta 4 step of length dt [s]."""
    k1 = f(x, u, a, e)
    k2 = f(x + 0.5 * dt * k1, u, a, e)
    k3 = f(x + 0.5 * dt * k2, u, a, e)
    k4 = f(x + dt * k3, u, a, e)
    x_next: np.ndarray = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x_next
