"""Flight-test manoeuvres: control inputs on top of a trim, and the responses they give.

A manoeuvre is a schedule of control changes (normalised, the book's signs: + aileron
rolls right, + elevator pitches nose up, + rudder yaws nose right) added to the trimmed
controls: a doublet, a step or a pulse on one surface. ``fly`` flies one from a trim
of our model open loop (no autopilot) and samples the response; any other model that
fills a ``Response`` from the same schedule (tests/support/jsbsim_dynamics.py flies
JSBSim) is measured with the same figures (sitl.sim.mode_fit).
"""

from dataclasses import dataclass

import numpy as np

from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.environment.conditions import Environment
from sitl.model import dynamics, integrators
from sitl.model.layout import U_AILERON, U_ELEVATOR, U_RUDDER, X_P, X_Q, X_R
from sitl.model.outputs import O_AIRSPEED, O_ALPHA, O_BETA, O_PITCH, O_ROLL, flight_outputs
from sitl.profile.aircraft import AircraftProfile
from sitl.sim.simulation import SITL_DT_S, advance
from sitl.sim.trim import trim

SURFACES = {"aileron": U_AILERON, "elevator": U_ELEVATOR, "rudder": U_RUDDER}


@dataclass(frozen=True)
class Manoeuvre:
    """``amplitude`` on ``surface`` from ``start_s``: a step, a pulse or a doublet.

    kind "step": held from ``start_s`` on; "pulse": held for ``width_s``; "doublet":
    +amplitude for ``width_s``, then -amplitude for ``width_s``, then nothing.
    """

    surface: str
    kind: str
    amplitude: float
    width_s: float = 0.0
    start_s: float = 0.0

    def __post_init__(self) -> None:
        """Refuse an unknown surface or kind (ValueError)."""
        if self.surface not in SURFACES:
            raise ValueError(f"surface {self.surface!r}: one of {sorted(SURFACES)}")
        if self.kind not in ("step", "pulse", "doublet"):
            raise ValueError(f"kind {self.kind!r}: step, pulse or doublet")

    def input(self, t_s: float) -> float:
        """The change of the surface's normalised command at time ``t_s`` [s]."""
        t = t_s - self.start_s
        if t < 0.0:
            return 0.0
        if self.kind == "step":
            return self.amplitude
        if t < self.width_s:
            return self.amplitude
        if self.kind == "doublet" and t < 2.0 * self.width_s:
            return -self.amplitude
        return 0.0


@dataclass(frozen=True)
class Response:
    """Sampled time histories of a manoeuvre, SI units and radians.

    ``load_factor`` is the body -z specific force at the CG over g (1 in level flight,
    less the thrust's share) under the controls of the step before the sample (at t = 0
    the trim's). Arrays of one length, one row per sample.
    """

    time_s: np.ndarray
    p_radps: np.ndarray
    q_radps: np.ndarray
    r_radps: np.ndarray
    alpha_rad: np.ndarray
    beta_rad: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    airspeed_mps: np.ndarray
    load_factor: np.ndarray


def fly(
    aircraft: AircraftProfile,
    alt_m: float,
    airspeed_mps: float,
    manoeuvre: Manoeuvre,
    duration_s: float,
    every: int = 1,
) -> Response:
    """Fly ``manoeuvre`` from a level trim of ``aircraft``; the sampled response.

    The trim is at ``airspeed_mps`` [m/s TAS] and ``alt_m`` [m] (ISA, still air); the
    flight open loop for ``duration_s`` [s] at the simulator's step (RK4,
    sitl.sim.simulation.SITL_DT_S); a sample every ``every`` steps, from t = 0.
    """
    environment = Environment(atmosphere="isa", earth="wgs84")
    start = trim(aircraft, environment, alt_m=alt_m, airspeed_mps=airspeed_mps)
    a = aircraft.pack()
    e = environment.pack()
    x = start.state.to_array()
    trimmed = start.controls.to_array()
    slot = SURFACES[manoeuvre.surface]
    steps = round(duration_s / SITL_DT_S)
    rows = []
    u = trimmed.copy()  # the controls of the step before: at t = 0 the trim's
    for k in range(steps + 1):
        t = k * SITL_DT_S
        if k % every == 0:
            out = flight_outputs(x, e)
            _, _, fz = dynamics.specific_force_mps2(x, u, a, e)
            rows.append(
                (t, x[X_P], x[X_Q], x[X_R], out[O_ALPHA], out[O_BETA], out[O_ROLL],
                 out[O_PITCH], out[O_AIRSPEED], -fz / STANDARD_GRAVITY_MPS2)
            )  # fmt: skip
        u[slot] = trimmed[slot] + manoeuvre.input(t)
        if k < steps:
            x = advance(integrators.INTEGRATOR_RK4, x, u, a, e, SITL_DT_S)
    return Response(*(np.array(column) for column in zip(*rows, strict=True)))
