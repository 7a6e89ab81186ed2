"""Trim: the controls and attitude of steady, straight, wings-level flight.

Five quantities describe such a flight: true airspeed, angle of attack, throttle,
flight path angle and elevator. The elevator is always solved; of the other four,
two are given and two solved, which covers the usual cases:

| given                  | solved                       | use                      |
|------------------------|------------------------------|--------------------------|
| airspeed, gamma = 0    | alpha, throttle              | level cruise trim        |
| airspeed, throttle     | alpha, gamma                 | climb at full throttle   |
| alpha, gamma = 0       | airspeed, throttle           | stall speed (alpha max)  |
| throttle, gamma = 0    | airspeed, alpha              | maximum level speed      |

The residuals are the body accelerations U', W' and Q' of the pure derivative
function (no sideslip, no rates, still air); Newton's method with a
finite-difference Jacobian drives them to zero. A propulsion model with a shaft
(sitl.model.powerplant.propulsion: piston engine and propeller) adds its shaft speed as a further
unknown and X_PROP_SPEED' = 0 as a fourth residual; its power setting (the throttle
after the lag) is the throttle. ``steady_engine`` settles the shaft of any start
that is not trimmed.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from sitl.environment.conditions import Environment
from sitl.limits import clip_python as clip
from sitl.model import dynamics
from sitl.model.layout import (
    N_CONTROLS,
    U_ELEVATOR,
    U_THROTTLE,
    X_POWER_SETTING,
    X_PROP_SPEED,
    X_Q,
    X_U,
    X_W,
)
from sitl.model.powerplant import engine, propulsion
from sitl.model.state import Controls, State
from sitl.profile.aircraft import AircraftProfile, ModelOptions

MAX_ITERATIONS = 60
TOLERANCE = 1e-9  # on the residual accelerations [m/s^2, rad/s^2]
FD_STEP = 1e-7  # relative finite-difference step on the unknowns
ALPHA_LIMIT_RAD = math.radians(30.0)  # a trim beyond this is no steady flight
GAMMA_LIMIT_RAD = math.radians(60.0)
MIN_AIRSPEED_MPS = 1.0

# Newton moves each unknown at most this far per iteration (a damped Newton).
_MAX_MOVE = {"airspeed": 5.0, "alpha": 0.1, "throttle": 0.2, "gamma": 0.1, "elevator": 0.2,
             "prop_speed": 30.0}  # fmt: skip
_FIRST_GUESS = {"airspeed": 50.0, "alpha": 0.05, "throttle": 0.5, "gamma": 0.0, "elevator": 0.0}

# The steady shaft speed is searched from this multiple of the rated speed down to
# rest (a fixed-pitch propeller overspeeds in a dive: 1.1 x rated at full throttle
# and maximum level speed), in SHAFT_SCAN_STEPS steps, each bracket then bisected.
SHAFT_SCAN_TOP = 2.0
SHAFT_SCAN_STEPS = 80
SHAFT_BISECTIONS = 60


class TrimError(RuntimeError):
    """No steady straight flight exists (or was found) for the asked condition."""


@dataclass(frozen=True)
class Trim:
    """A trimmed condition: the state to start from and the controls that hold it."""

    state: State
    controls: Controls
    airspeed_mps: float
    alpha_rad: float
    gamma_rad: float  # flight path angle, + climbing [rad]

    @property
    def climb_rate_mps(self) -> float:
        """Rate of climb [m/s] (still air)."""
        return -self.state.velocity_ned_mps[2]


def steady_shaft_speed_radps(x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray) -> float:
    """Shaft speed [rad/s] at which X_PROP_SPEED' = 0 in state x under controls u.

    The power setting is taken at the throttle. Of the speeds where the shaft turns
    steadily, the highest stable one (omega' falls through zero): the running engine,
    or the windmill of a failed one; 0 when the propeller stops, and 0 for a model
    without a shaft.
    """
    if not propulsion.has_shaft(a):
        return 0.0
    x = x.copy()
    x[X_POWER_SETTING] = clip(u[U_THROTTLE], 0.0, 1.0)

    def rate(omega: float) -> float:
        x[X_PROP_SPEED] = omega
        return float(dynamics.loads(x, u, a, e)[6])

    top = SHAFT_SCAN_TOP * a[engine.ENGINE_SLOTS_START + engine.E_RATED_SPEED]
    above = top
    if rate(above) > 0.0:
        raise TrimError(f"the shaft still speeds up at {top * 30.0 / math.pi:.0f} rpm")
    for below in np.linspace(top, 0.0, SHAFT_SCAN_STEPS + 1)[1:]:
        if rate(below) > 0.0:
            for _ in range(SHAFT_BISECTIONS):
                middle = 0.5 * (above + below)
                if rate(middle) > 0.0:
                    below = middle
                else:
                    above = middle
            omega_radps: float = 0.5 * (above + below)
            return omega_radps
        above = below
    return 0.0


def steady_engine(
    aircraft: AircraftProfile,
    environment: Environment,
    state: State,
    controls: Controls,
    options: ModelOptions | None = None,
) -> State:
    """``state`` with its engine steady under ``controls``, for a start that is not trimmed.

    The power setting is the throttle and the shaft turns at its steady speed
    (``steady_shaft_speed_radps``); a model without a shaft keeps a shaft speed of 0.
    """
    x = state.to_array()
    u = controls.to_array()
    setting = clip(controls.throttle, 0.0, 1.0)
    speed = steady_shaft_speed_radps(x, u, aircraft.pack(options), environment.pack())
    return dataclasses.replace(state, prop_speed_radps=speed, power_setting=setting)


def trim(
    aircraft: AircraftProfile,
    environment: Environment,
    *,
    alt_m: float,
    airspeed_mps: float | None = None,
    alpha_rad: float | None = None,
    throttle: float | None = None,
    gamma_rad: float | None = None,
    lat_deg: float = 0.0,
    lon_deg: float = 0.0,
    heading_deg: float = 0.0,
    options: ModelOptions | None = None,
    guess: dict[str, float] | None = None,
) -> Trim:
    """Trim for steady straight flight at an altitude [m]; see the module table.

    Give two of airspeed [m/s TAS], alpha [rad], throttle [0..1] and gamma [rad];
    with only one given, gamma = 0 (level). ``guess`` overrides first guesses of the
    unknowns (e.g. {"airspeed": 70.0} for the fast branch of the maximum speed).
    Raises TrimError when the flight needs a throttle outside [0, 1], an elevator
    outside [-1, 1], an angle of attack beyond 30 deg or does not converge.
    """
    given = {
        name: value
        for name, value in (
            ("airspeed", airspeed_mps),
            ("alpha", alpha_rad),
            ("throttle", throttle),
            ("gamma", gamma_rad),
        )
        if value is not None
    }
    if len(given) == 1 and "gamma" not in given:
        given["gamma"] = 0.0
    if len(given) != 2:
        raise ValueError("give two of airspeed_mps, alpha_rad, throttle and gamma_rad")
    unknowns = [n for n in ("airspeed", "alpha", "throttle", "gamma") if n not in given]
    unknowns.append("elevator")
    a = aircraft.pack(options)
    e = environment.pack()
    shaft = propulsion.has_shaft(a)
    if shaft:
        unknowns.append("prop_speed")
    if any(w != 0.0 for w in environment.wind_ned_mps):
        raise ValueError("trim is defined in still air")
    first = {**_FIRST_GUESS, **(guess or {})}
    label = ", ".join(f"{k} {v:g}" for k, v in given.items())

    def values(z: np.ndarray) -> dict[str, float]:
        return {**given, **dict(zip(unknowns, z.tolist(), strict=True))}

    def build(v: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        state = State.level(
            airspeed_mps=max(v["airspeed"], MIN_AIRSPEED_MPS),
            alt_m=alt_m,
            lat_deg=lat_deg,
            lon_deg=lon_deg,
            heading_deg=heading_deg,
            alpha_rad=v["alpha"],
            pitch_rad=v["alpha"] + v["gamma"],
        )
        u = np.zeros(N_CONTROLS)
        u[U_ELEVATOR] = v["elevator"]
        u[U_THROTTLE] = v["throttle"]
        x = state.to_array()
        x[X_POWER_SETTING] = v["throttle"]
        x[X_PROP_SPEED] = v.get("prop_speed", 0.0)
        return x, u

    def residual(z: np.ndarray) -> np.ndarray:
        x, u = build(values(z))
        xdot = dynamics.derivatives(x, u, a, e)
        rates = [xdot[X_U], xdot[X_W], xdot[X_Q]]
        return np.array([*rates, xdot[X_PROP_SPEED]] if shaft else rates)

    if shaft and "prop_speed" not in first:
        x, u = build({**first, **given})
        first["prop_speed"] = steady_shaft_speed_radps(x, u, a, e)
    z = np.array([first[n] for n in unknowns])
    max_move = np.array([_MAX_MOVE[n] for n in unknowns])
    size = len(unknowns)
    for _ in range(MAX_ITERATIONS):
        r = residual(z)
        if np.max(np.abs(r)) < TOLERANCE:
            break
        jacobian = np.empty((size, size))
        for j in range(size):
            dz = np.zeros(size)
            dz[j] = FD_STEP * max(1.0, abs(z[j]))
            jacobian[:, j] = (residual(z + dz) - r) / dz[j]
        try:
            move = np.linalg.solve(jacobian, -r)
        except np.linalg.LinAlgError as error:
            raise TrimError(f"trim at {label}: singular Jacobian") from error
        move *= min(1.0, float(np.min(max_move / np.maximum(np.abs(move), 1e-300))))
        z = z + move
        if not np.all(np.isfinite(z)):
            raise TrimError(f"trim at {label} diverged")
    else:
        raise TrimError(f"trim at {label}, {alt_m:.0f} m did not converge")

    v = values(z)
    problems = []
    if abs(v["alpha"]) > ALPHA_LIMIT_RAD:
        problems.append(f"alpha {math.degrees(v['alpha']):.1f} deg")
    if abs(v["elevator"]) > 1.0:
        problems.append(f"elevator {v['elevator']:+.2f} beyond its travel")
    if not 0.0 <= v["throttle"] <= 1.0:
        problems.append(f"throttle {v['throttle']:.2f}")
    if abs(v["gamma"]) > GAMMA_LIMIT_RAD:
        problems.append(f"flight path {math.degrees(v['gamma']):.1f} deg")
    if v["airspeed"] < MIN_AIRSPEED_MPS:
        problems.append(f"airspeed {v['airspeed']:.1f} m/s")
    if v.get("prop_speed", 0.0) < 0.0:
        problems.append(f"shaft speed {v['prop_speed']:.1f} rad/s")
    if problems:
        raise TrimError(f"no steady flight at {label}, {alt_m:.0f} m: needs " + ", ".join(problems))
    x, _ = build(v)
    return Trim(
        state=State.from_array(x),
        controls=Controls(elevator=v["elevator"], throttle=v["throttle"]),
        airspeed_mps=v["airspeed"],
        alpha_rad=v["alpha"],
        gamma_rad=v["gamma"],
    )
