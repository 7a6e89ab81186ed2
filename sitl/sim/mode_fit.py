"""The dynamic figures of an aircraft, measured from its responses to flight-test inputs.

One set of manoeuvres (sitl.sim.manoeuvres) flown from a level trim, and the figures
read from the responses: the modes fitted (phugoid, short period, Dutch roll: a
damped oscillation; roll subsidence: a first-order lag; spiral: an exponential) and
the control powers (peak pitch rate and sideslip per unit of a doublet, load factor
per unit of an elevator step, roll rate per unit of an aileron step; the roll
subsidence by equation error, ``roll_damping_1ps``). ``measure``
takes any function that flies a manoeuvre, so that two models (ours and JSBSim's,
tests/reference/test_c172_dynamics_vs_jsbsim.py) are measured by the same code.

The oscillations are fitted by linear prediction (Prony's method): the response,
sampled every ``dt``, twice differenced to remove a constant and a linear drift (a
slower mode), obeys y[k] = a1 y[k-1] + a2 y[k-2] for one damped mode; the roots z of
z^2 - a1 z - a2 give s = ln(z) / dt, natural frequency |s|, damping -Re(s) / |s|.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sitl.sim.manoeuvres import Manoeuvre, Response

Flyer = Callable[[Manoeuvre, float], Response]
"""Flies a manoeuvre for a duration [s] from the trim and returns the response."""

# The manoeuvres, each added to the trimmed controls (normalised, the book's signs)
PHUGOID_PULSE = Manoeuvre("elevator", "pulse", 0.1, width_s=1.0)
PHUGOID_S = 150.0  # about six phugoid periods
PHUGOID_FIT_FROM_S = 8.0  # the short period has long decayed
PHUGOID_FIT_DT_S = 0.5
# the fit ends where the bank first passes this: a spiral divergence excited by the
# pulse (JSBSim's at 35 m/s, its propeller torque changing with the speed: 10 deg of
# bank by 100 s) turns the phugoid into a spiral dive
PHUGOID_MAX_BANK_RAD = math.radians(3.0)
ELEVATOR_DOUBLET = Manoeuvre("elevator", "doublet", 0.1, width_s=0.5)
SHORT_PERIOD_S = 4.0
SHORT_PERIOD_FIT_DT_S = 0.05
ELEVATOR_STEP = Manoeuvre("elevator", "step", 0.05)
LOAD_FACTOR_AT_S = 2.5
RUDDER_DOUBLET = Manoeuvre("rudder", "doublet", 0.1, width_s=1.0)
DUTCH_ROLL_S = 14.0
DUTCH_ROLL_FIT_FROM_S = 2.5  # after the doublet, the roll subsidence gone
DUTCH_ROLL_FIT_DT_S = 0.1
AILERON_STEP = 0.3
ROLL_RATE_AT_S = 1.0
ROLL_MODE_FIT_S = (0.1, 1.0)  # the equation-error window, past the models' first steps
SPIRAL_PULSE = Manoeuvre("aileron", "pulse", 0.05, width_s=1.0)
SPIRAL_S = 120.0
SPIRAL_FIT_FROM_S = 20.0  # the Dutch roll has decayed
SPIRAL_BANK_AT_S = (20.0, 60.0, 120.0)


@dataclass(frozen=True)
class Oscillation:
    """A damped mode: natural frequency [rad/s] and damping ratio [-]."""

    natural_frequency_radps: float
    damping_ratio: float

    @property
    def period_s(self) -> float:
        """Damped period 2 pi / (omega_n sqrt(1 - zeta^2)) [s]."""
        return (
            2.0 * math.pi / (self.natural_frequency_radps * math.sqrt(1.0 - self.damping_ratio**2))
        )


@dataclass(frozen=True)
class Figures:
    """The dynamic figures of one trimmed condition.

    Units are in the names; per unit: per unit of normalised command.
    """

    phugoid: Oscillation
    short_period: Oscillation
    pitch_rate_per_unit_degps: float  # peak |q| in the elevator doublet
    load_factor_per_unit: float  # load-factor change 2.5 s into an elevator step [g]
    dutch_roll: Oscillation
    sideslip_per_unit_deg: float  # peak |beta| in the rudder doublet
    roll_time_constant_s: float
    roll_rate_right_per_unit_degps: float  # 1 s into a +0.3 aileron step
    roll_rate_left_per_unit_degps: float  # 1 s into a -0.3 step (as a positive number)
    spiral_rate_1ps: float  # exponent of the bank after a pulse: > 0 diverges
    spiral_bank_deg: tuple[float, float, float]  # bank at SPIRAL_BANK_AT_S

    @property
    def spiral_time_s(self) -> float:
        """Time to double (diverging) or to half (converging) the bank [s]."""
        return math.log(2.0) / abs(self.spiral_rate_1ps)

    @property
    def roll_rate_mean_per_unit_degps(self) -> float:
        """Mean of the right and left roll rates per unit [deg/s]."""
        return 0.5 * (self.roll_rate_right_per_unit_degps + self.roll_rate_left_per_unit_degps)


def resample(t: np.ndarray, y: np.ndarray, start_s: float, end_s: float, dt: float) -> np.ndarray:
    """``y(t)`` linearly interpolated every ``dt`` [s] from ``start_s`` to ``end_s``."""
    samples: np.ndarray = np.interp(np.arange(start_s, end_s + 1e-9, dt), t, y)
    return samples


def damped_mode(y: np.ndarray, dt: float) -> Oscillation:
    """The dominant damped oscillation of ``y`` sampled every ``dt`` [s].

    Prony's method (the module note), a constant and a linear drift removed. Raises
    ValueError when the fit finds no oscillation (real roots).
    """
    d = y[2:] - 2.0 * y[1:-1] + y[:-2]
    basis = np.column_stack([d[1:-1], d[:-2]])
    (a1, a2), *_ = np.linalg.lstsq(basis, d[2:], rcond=None)
    roots = np.roots([1.0, -a1, -a2])
    if abs(roots[0].imag) < 1e-12:
        raise ValueError(f"no oscillation in the response (roots {roots})")
    s = np.log(complex(roots[0])) / dt
    omega = abs(s)
    return Oscillation(float(omega), float(-s.real / omega))


def roll_damping_1ps(response: Response, start_s: float, end_s: float) -> float:
    """The roll damping L_p [1/s] of a response, by equation error over [start_s, end_s].

    Least squares of p' = c + L_p p + L_beta beta + L_r r (p' by central differences,
    c the constant aileron's moment): the roll subsidence's rate, -1 / its time constant,
    without the lag of a model's first step or the Dutch roll's share of p.
    """
    t, p = response.time_s, response.p_radps
    p_dot = np.gradient(p, t)
    window = (t >= start_s) & (t <= end_s)
    basis = np.column_stack(
        [np.ones(int(window.sum())), p[window], response.beta_rad[window], response.r_radps[window]]
    )
    coefficients, *_ = np.linalg.lstsq(basis, p_dot[window], rcond=None)
    return float(coefficients[1])


def exponential_rate(t: np.ndarray, y: np.ndarray) -> float:
    """The rate lambda [1/s] of |y| = A exp(lambda t), least squares on log |y| (y of one sign)."""
    if np.any(y == 0.0) or (np.any(y > 0.0) and np.any(y < 0.0)):
        raise ValueError("the bank crosses zero: no single exponential")
    slope, _ = np.polyfit(t, np.log(np.abs(y)), 1)
    return float(slope)


def measure(fly: Flyer) -> Figures:
    """Fly every manoeuvre with ``fly`` and read the figures (see the module note)."""
    phugoid = fly(PHUGOID_PULSE, PHUGOID_S)
    banked = np.flatnonzero(np.abs(phugoid.roll_rad) > PHUGOID_MAX_BANK_RAD)
    level_until = float(phugoid.time_s[banked[0]]) if len(banked) else PHUGOID_S
    speed = resample(phugoid.time_s, phugoid.airspeed_mps, PHUGOID_FIT_FROM_S, level_until,
                     PHUGOID_FIT_DT_S)  # fmt: skip

    doublet = fly(ELEVATOR_DOUBLET, SHORT_PERIOD_S)
    end = 2.0 * ELEVATOR_DOUBLET.width_s
    q = resample(doublet.time_s, doublet.q_radps, end, SHORT_PERIOD_S, SHORT_PERIOD_FIT_DT_S)

    step = fly(ELEVATOR_STEP, LOAD_FACTOR_AT_S)
    load = (step.load_factor[-1] - step.load_factor[0]) / ELEVATOR_STEP.amplitude

    rudder = fly(RUDDER_DOUBLET, DUTCH_ROLL_S)
    beta = resample(rudder.time_s, rudder.beta_rad, DUTCH_ROLL_FIT_FROM_S, DUTCH_ROLL_S,
                    DUTCH_ROLL_FIT_DT_S)  # fmt: skip

    rates = []
    tau = 0.0
    for sign in (1.0, -1.0):
        roll = fly(Manoeuvre("aileron", "step", sign * AILERON_STEP), ROLL_RATE_AT_S)
        p = roll.p_radps - roll.p_radps[0]
        rates.append(math.degrees(sign * p[-1]) / AILERON_STEP)
        if sign > 0.0:
            tau = -1.0 / roll_damping_1ps(roll, *ROLL_MODE_FIT_S)

    spiral = fly(SPIRAL_PULSE, SPIRAL_S)
    late = spiral.time_s >= SPIRAL_FIT_FROM_S
    banks = np.interp(SPIRAL_BANK_AT_S, spiral.time_s, spiral.roll_rad)

    return Figures(
        phugoid=damped_mode(speed, PHUGOID_FIT_DT_S),
        short_period=damped_mode(q, SHORT_PERIOD_FIT_DT_S),
        pitch_rate_per_unit_degps=math.degrees(
            float(np.max(np.abs(doublet.q_radps - doublet.q_radps[0])))
        )
        / ELEVATOR_DOUBLET.amplitude,
        load_factor_per_unit=float(load),
        dutch_roll=damped_mode(beta, DUTCH_ROLL_FIT_DT_S),
        sideslip_per_unit_deg=math.degrees(
            float(np.max(np.abs(rudder.beta_rad - rudder.beta_rad[0])))
        )
        / RUDDER_DOUBLET.amplitude,
        roll_time_constant_s=tau,
        roll_rate_right_per_unit_degps=rates[0],
        roll_rate_left_per_unit_degps=rates[1],
        spiral_rate_1ps=exponential_rate(
            spiral.time_s[late], spiral.roll_rad[late] - spiral.roll_rad[0]
        ),
        spiral_bank_deg=tuple(float(math.degrees(b - spiral.roll_rad[0])) for b in banks),  # type: ignore[arg-type]
    )
