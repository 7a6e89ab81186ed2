"""The step: the one place that orders what happens in a physics step.

    controls (validated, clipped) -> integrate f (environment -> aerodynamics ->
    propulsion -> rigid body -> kinematics -> navigator) -> renormalise the
    attitude -> check the state is finite -> advance the clock.

``Simulation`` holds the arrays and the clock; everything it calls is pure.
"""

import math
from dataclasses import dataclass, field, fields

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.environment.conditions import Environment
from sitl.limits import clip
from sitl.model import contact, dynamics, gear, integrators, navigator
from sitl.model.layout import (
    A_GEAR_BLOCK,
    E_EARTH,
    E_WIND_D,
    E_WIND_E,
    E_WIND_N,
    N_CONTROLS,
    U_AILERON,
    U_BRAKE,
    U_ELEVATOR,
    U_RUDDER,
    U_THROTTLE,
    X_ALT,
    X_LAT,
    X_LON,
    X_P,
    X_Q,
    X_Q0,
    X_Q1,
    X_Q2,
    X_Q3,
    X_R,
    X_U,
    X_V,
    X_W,
)
from sitl.model.outputs import flight_outputs
from sitl.model.state import Controls, State
from sitl.model.truth import (
    N_SUMS,
    S_KZ,
    S_U0,
    S_V0,
    S_W0,
    Truth,
    TruthFields,
    interval_truth_fields,
    truth_fields,
)
from sitl.profile.aircraft import AircraftProfile, ModelOptions

BOOK_DT_S = 0.1  # the book's loop period (docs/MODEL.md)
SITL_DT_S = 0.004  # 250 Hz, the IMU rate PX4 expects (docs/PROTOCOL.md, IMU_INTEG_RATE)
# Longest step at which the landing gear is stable under RK4: its friction mode is
# about -290 1/s (sitl.model.gear, FRICTION_SPEED_SCALE_MPS) and RK4 is stable to
# |lambda dt| < 2.79, so 9.6 ms; 10 ms with the rounding the number deserves.
MAX_GROUND_DT_S = 0.01


class NonFiniteStateError(RuntimeError):
    """The integration produced NaN or infinity (the model departed)."""

    def __init__(self, time_s: float) -> None:
        """Name the simulated time [s] at which the state stopped being finite."""
        super().__init__(
            f"the state became non-finite at t = {time_s:.3f} s "
            "(the model departed: the integration is unstable at this step size)"
        )
        self.time_s = time_s


class CrashError(RuntimeError):
    """The aircraft crashed (a hard landing or a structure strike): the flight is over."""

    def __init__(self, time_s: float, event: contact.ContactEvent) -> None:
        """Name the simulated time [s] and the event with its numbers."""
        super().__init__(f"crash at t = {time_s:.3f} s: {event.message}")
        self.time_s = time_s
        self.event = event


class InvalidControlsError(ValueError):
    """Controls that are NaN or infinite: rejected, never integrated."""


@kernel
def advance(
    method: int, x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray, dt: float
) -> np.ndarray:
    """One integrator step, then the attitude renormalised and the position wrapped."""
    # (the derivative is named through its module: numba caches code that passes a
    # module attribute as a function argument, not an imported name)
    if method == integrators.INTEGRATOR_EULER:
        y = integrators.euler(dynamics.derivatives, x, u, a, e, dt)
    else:
        y = integrators.rk4(dynamics.derivatives, x, u, a, e, dt)
    norm = math.sqrt(y[X_Q0] ** 2 + y[X_Q1] ** 2 + y[X_Q2] ** 2 + y[X_Q3] ** 2)
    if norm > 0.0:
        for i in range(X_Q0, X_Q3 + 1):
            y[i] /= norm
    y[X_LAT], y[X_LON] = navigator.wrap_position(y[X_LAT], y[X_LON])
    return y


@kernel
def advance_many(
    method: int, x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray, dt: float, n: int
) -> np.ndarray:
    """``n`` steps under constant controls (for trims, benchmarks and batch runs)."""
    for _ in range(n):
        x = advance(method, x, u, a, e, dt)
    return x


# Outcomes of a checked step
STEP_OK = 0
STEP_BAD_CONTROLS = 1  # a control was NaN or infinite: nothing integrated
STEP_DEPARTED = 2  # the state became non-finite: the last finite state kept


@kernel
def clip_controls(u: np.ndarray) -> np.ndarray:
    """Controls clipped to their ranges: surfaces [-1, 1], throttle, brake [0, 1] (a copy)."""
    clipped = np.empty(N_CONTROLS)
    for i in range(N_CONTROLS):
        low = 0.0 if i in (U_THROTTLE, U_BRAKE) else -1.0
        clipped[i] = clip(u[i], low, 1.0)
    return clipped


STEP_CONTACT = 3  # a ground contact event (touchdown, liftoff or crash) at the last step


@kernel
def _motion_terms(x: np.ndarray, e: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """(P, Q, R) and the kinematic terms of (U', V', W') at state x: U' = f + these.

    The rigid body (sitl.model.rigid_body): U' = V R - W Q + g_x + f_x and likewise, g in
    body axes (the third DCM row times the navigator's gravity).
    """
    q0, q1, q2, q3 = x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3]
    g = navigator.gravity_mps2(int(e[E_EARTH]), x[X_LAT], x[X_ALT])
    _, _, _, _, _, _, c31, c32, c33 = frames.quaternion_to_dcm(q0, q1, q2, q3)
    u, v, w, p, q, r = x[X_U], x[X_V], x[X_W], x[X_P], x[X_Q], x[X_R]
    return p, q, r, v * r - w * q + c31 * g, w * p - u * r + c32 * g, u * q - v * p + c33 * g


# Height [m] above the gear's reach (``gear_reach_m``) over the ground beyond which a
# step cannot touch it: a point's height is alt - (DCM row 3 . r) - ground, and the
# row is a unit vector to ~1e-16; a metre is ample.
CONTACT_CLEARANCE_M = 1.0


def gear_reach_m(a: np.ndarray) -> float:
    """The largest distance [m] from the CG of a gear point (wheel contact or structure).

    No point is lower than the CG by more than this, whatever the attitude: above
    the ground by more (and CONTACT_CLEARANCE_M), contact.contact_check finds nothing.
    """
    n_structure = int(a[A_GEAR_BLOCK + gear.G_N_STRUCTURE])
    wheels = [A_GEAR_BLOCK + gear.G_WHEELS + i * gear.WHEEL_SIZE for i in range(gear.N_WHEELS)]
    points = [A_GEAR_BLOCK + gear.G_STRUCTURE + j * gear.POINT_SIZE for j in range(n_structure)]
    return max((math.hypot(a[k], a[k + 1], a[k + 2]) for k in wheels + points), default=0.0)


@kernel
def checked_advance(
    method: int,
    x: np.ndarray,
    x_before: np.ndarray,
    given: np.ndarray,
    u: np.ndarray,
    a: np.ndarray,
    e: np.ndarray,
    dt: float,
    n: int,
    sums: np.ndarray,
    integrate: bool,
    start: bool,
    clear_alt: float,
) -> tuple[int, int]:
    """Up to ``n`` steps with validated, clipped controls, in place: (steps taken, STEP_*).

    The controls ``given`` (layout U_*), clipped, are written to ``u``, and the
    state x advances in place. Stops early at the first non-finite state
    (STEP_DEPARTED: x is the last finite state) or right after the first step with a
    ground contact event (STEP_CONTACT: ``x_before`` is the state one step before x;
    the caller reads the event with contact.check_contact; it is checked for only
    below ``clear_alt`` [m MSL], above which no gear point can reach the ground:
    Simulation's ``_clear_alt_m``). A NaN never reaches the physics: non-finite
    controls (STEP_BAD_CONTROLS) leave x and u untouched.

    ``integrate``: each accepted step from x_k to x_k+1 is also added to ``sums``
    (S_*, in place; ``start``: zeroed first and the body velocity at x recorded):
    the trapezoid (t(x_k) + t(x_k+1)) / 2 of the body rates and of the kinematic
    terms (``_motion_terms``); with the change of the body velocity these give an
    interval's mean specific force (MotionInterval). The states are the same bit for
    bit with or without it. (Arrays in, two numbers out: returning arrays to Python
    costs more than this call's arithmetic.)
    """
    for i in range(N_CONTROLS):
        if not math.isfinite(given[i]):
            return 0, STEP_BAD_CONTROLS
    clipped = clip_controls(given)
    u[:] = clipped
    if integrate and start:
        sums[:] = 0.0
        sums[S_U0], sums[S_V0], sums[S_W0] = x[X_U], x[X_V], x[X_W]
    before = _motion_terms(x, e) if integrate else (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    current = x
    for k in range(n):
        y = advance(method, current, clipped, a, e, dt)
        for i in range(y.shape[0]):
            if not math.isfinite(y[i]):
                x[:] = current
                return k, STEP_DEPARTED
        if integrate:
            after = _motion_terms(y, e)
            for i in range(S_KZ + 1):
                sums[i] += 0.5 * (before[i] + after[i])
            before = after
        # (contact.contact_check only near the ground: it finds nothing above clear_alt)
        if current[X_ALT] > clear_alt and y[X_ALT] > clear_alt:
            code = contact.CONTACT_NONE
        else:
            code, _, _, _ = contact.contact_check(current, y, a, e)
        if code != contact.CONTACT_NONE:
            x_before[:] = current
            x[:] = y
            return k + 1, STEP_CONTACT
        current = y
    x[:] = current
    return n, STEP_OK


@kernel
def checked_advance_truth(
    method: int,
    x: np.ndarray,
    x_before: np.ndarray,
    given: np.ndarray,
    u: np.ndarray,
    a: np.ndarray,
    e: np.ndarray,
    dt: float,
    n: int,
    sums: np.ndarray,
    integrate: bool,
    start: bool,
    clear_alt: float,
    steps_before: int,
) -> tuple[int, int, TruthFields]:
    """``checked_advance``, then the truth's fields at the state it stopped at.

    (steps taken, STEP_*, fields): ``integrate``, sitl.model.truth.interval_truth_fields
    of the interval (``steps_before`` steps in it before this call), else
    sitl.model.truth.truth_fields (Truth.from_fields builds the Truth): the steps and the
    truth in one compiled call. The fields are meaningful after STEP_OK only.
    """
    taken, outcome = checked_advance(
        method, x, x_before, given, u, a, e, dt, n, sums, integrate, start, clear_alt
    )
    if integrate:
        fields = interval_truth_fields(x, e, sums, steps_before + taken, dt)
    else:
        fields = truth_fields(x, u, a, e)
    return taken, outcome, fields


class MotionInterval:
    """What an integrating IMU sees over an interval of physics steps.

    A real IMU integrates its samples into a delta angle and a delta velocity over
    each output interval; divided by the interval these are the mean body rate and
    the mean specific force. Here: the mean rate is the trapezoidal mean of the
    step-end rates, and the mean specific force is the exact change of the body
    velocity over the interval less the trapezoidal mean of the kinematic terms
    (rotation and gravity, U' = f + those): no extra evaluation of the loads
    (sitl.model.truth.interval_truth_fields; the sums' slots S_* are sitl.model.truth's).
    """

    __slots__ = ("restarted", "start_steps", "steps", "sums")

    def __init__(self, x: np.ndarray, steps: int) -> None:
        """An empty interval starting at state x after ``steps`` physics steps."""
        self.start_steps = steps
        self.steps = 0
        self.sums = np.zeros(N_SUMS)
        self.sums[S_U0], self.sums[S_V0], self.sums[S_W0] = x[X_U], x[X_V], x[X_W]
        self.restarted = False  # True: the sums are to be set again by the next step

    def restart(self, steps: int) -> None:
        """Empty again, from now (after ``steps`` physics steps): its buffer reused.

        The sums are set again (zeros, the body velocity then) by the next step
        (``Simulation.step``: ``checked_advance``'s ``start``): take it before the
        state changes; until then the sums are stale.
        """
        self.start_steps = steps
        self.steps = 0
        self.restarted = True


@dataclass(frozen=True)
class SimulationConfig:
    """How to integrate: step [s], method ("euler" | "rk4") and the model switches."""

    dt_s: float = SITL_DT_S
    integrator: str = "rk4"
    options: ModelOptions = field(default_factory=ModelOptions)

    def supports_ground_contact(self) -> bool:
        """The stiff gear needs RK4 at <= 10 ms (its friction mode is ~ -290 1/s)."""
        return self.integrator == "rk4" and self.dt_s <= MAX_GROUND_DT_S

    def __post_init__(self) -> None:
        """Refuse a step that is not a positive finite number and unknown methods."""
        if not (math.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ValueError(f"dt_s must be a positive number of seconds, got {self.dt_s}")
        if self.integrator not in integrators.INTEGRATORS:
            known = ", ".join(integrators.INTEGRATORS)
            raise ValueError(f"unknown integrator {self.integrator!r} (known: {known})")


class Simulation:
    """One aircraft in one environment, advanced in fixed steps of simulated time.

    The clock is simulated time only; pacing against the wall clock belongs to the
    runner (lockstep, real time or as fast as possible).
    """

    def __init__(
        self,
        aircraft: AircraftProfile,
        environment: Environment,
        initial: State,
        config: SimulationConfig | None = None,
    ) -> None:
        """Start at ``initial`` (t = 0) with ``config`` (defaults: RK4 at 250 Hz)."""
        self.config = config or SimulationConfig()
        self.aircraft = aircraft
        self.environment = environment
        self._a = aircraft.pack(self.config.options)
        self._check_ground(environment)
        self._e = environment.pack()
        self._gear_reach_m = gear_reach_m(self._a)
        self._clear_alt_m = self._clear_alt()
        self._method = integrators.INTEGRATORS[self.config.integrator]
        # the state and the clipped controls, changed in place by each step; the
        # controls given and the state before a contact step: work buffers
        self._x = initial.to_array()
        self._x_before = np.empty_like(self._x)
        self._u = np.zeros(N_CONTROLS)
        self._u_given = np.empty(N_CONTROLS)
        self._no_sums = np.zeros(N_SUMS)  # (the sums argument of a step without interval)
        self.time_s = 0.0
        self.steps = 0
        self.contact_events: list[tuple[float, contact.ContactEvent]] = []
        self.crash: CrashError | None = None
        self._truth: Truth | None = None  # of the current state, controls and environment

    def _check_ground(self, environment: Environment) -> None:
        """Refuse a ground the integrator cannot hold the gear on (ValueError)."""
        if (
            environment.ground_alt_m is not None
            and self.aircraft.gear.present
            and not self.config.supports_ground_contact()
        ):
            raise ValueError(
                f"ground contact needs the rk4 integrator at dt <= {MAX_GROUND_DT_S} s "
                f"(got {self.config.integrator} at {self.config.dt_s} s)"
            )

    @property
    def state(self) -> State:
        """The current state (a frozen copy)."""
        return State.from_array(self._x)

    @property
    def controls(self) -> Controls:
        """The controls held over the last step (clipped)."""
        return Controls(
            aileron=float(self._u[U_AILERON]),
            elevator=float(self._u[U_ELEVATOR]),
            rudder=float(self._u[U_RUDDER]),
            throttle=float(self._u[U_THROTTLE]),
            brake=float(self._u[U_BRAKE]),
        )

    def altitude_and_ground_velocity(self) -> tuple[float, float, float]:
        """(altitude [m MSL], north, east velocity over the ground [m/s]) now.

        ``state.alt_m`` and ``state.velocity_ned_mps[:2]`` to the bit (the same
        arithmetic on the same numbers), without building the State: for the
        turbulence's update at every step (sitl.sim.world).
        """
        x = self._x
        q0, q1, q2, q3 = float(x[X_Q0]), float(x[X_Q1]), float(x[X_Q2]), float(x[X_Q3])
        c = frames.quaternion_to_dcm(q0, q1, q2, q3)
        vn, ve, _ = frames.body_to_ned(c, float(x[X_U]), float(x[X_V]), float(x[X_W]))
        return float(x[X_ALT]), vn, ve

    @property
    def state_array(self) -> np.ndarray:
        """The raw state vector (layout sitl.model.layout X_*); a copy."""
        return self._x.copy()

    def set_wind(self, wind_ned_mps: tuple[float, float, float]) -> None:
        """The wind [m/s, NED, the direction it blows to] held over the next steps.

        The environment's other fields stay; cheaper than set_environment for the
        per-step updates of turbulence and gusts.
        """
        self._e[E_WIND_N], self._e[E_WIND_E], self._e[E_WIND_D] = wind_ned_mps
        self._truth = None

    def set_environment(self, environment: Environment) -> None:
        """Change the environment (wind, atmosphere) from the next step on."""
        self._check_ground(environment)
        self.environment = environment
        self._e = environment.pack()
        self._clear_alt_m = self._clear_alt()
        self._truth = None

    def _clear_alt(self) -> float:
        """Altitude [m MSL] above which no gear point reaches the ground (-inf: none)."""
        ground_alt = self.environment.ground_alt_m
        if ground_alt is None or self._a[A_GEAR_BLOCK + gear.G_PRESENT] == 0.0:
            return -math.inf
        return ground_alt + self._gear_reach_m + CONTACT_CLEARANCE_M

    def truth(self) -> Truth:
        """What the sensors may measure now (sitl.model.truth.Truth; built once per state)."""
        if self._truth is None:
            self._truth = Truth.of(self.time_s, self._x, self._u, self._a, self._e)
        return self._truth

    def outputs(self) -> np.ndarray:
        """Derived outputs of the current state (layout sitl.model.outputs O_*)."""
        return flight_outputs(self._x, self._e)

    def start_interval(self) -> MotionInterval:
        """An empty MotionInterval from now (fill it with ``step(..., interval=)``)."""
        return MotionInterval(self._x, self.steps)

    def interval_truth(self, interval: MotionInterval) -> Truth:
        """The truth now, its IMU quantities the means over ``interval`` (>= 1 step)."""
        return Truth.of_interval(
            self.time_s, self._x, self._e, interval.sums, interval.steps, self.config.dt_s
        )

    def step(self, controls: Controls, n: int = 1, interval: MotionInterval | None = None) -> None:
        """Advance ``n`` steps holding ``controls``.

        Raises InvalidControlsError for non-finite controls (nothing is integrated),
        NonFiniteStateError if the state departs (the last finite state stays) and
        CrashError at a crash (then and at every later call). Touchdowns and
        liftoffs are recorded in ``contact_events`` with their times. ``interval``:
        each step taken is also added to it (MotionInterval; the same states).
        """
        self._steps(controls, n, interval, False)

    def step_truth(
        self, controls: Controls, n: int = 1, interval: MotionInterval | None = None
    ) -> Truth:
        """``step(controls, n, interval)``, then the truth at the new time.

        With ``interval`` the truth is ``interval_truth(interval)``, else ``truth()``
        (and then cached as it): the same Truth, with the steps in one compiled call
        when none of them has a ground contact. Raises as ``step``.
        """
        found = self._steps(controls, n, interval, True)
        if found is None:  # (the steps took more than one call)
            return self.truth() if interval is None else self.interval_truth(interval)
        truth = Truth.from_fields(self.time_s, found)
        if interval is None:
            self._truth = truth
        return truth

    def _steps(
        self, controls: Controls, n: int, interval: MotionInterval | None, want_truth: bool
    ) -> TruthFields | None:
        """``step``; ``want_truth``: the truth's fields when one call took all n steps."""
        if self.crash is not None:
            raise self.crash
        given = self._u_given  # (Controls.to_array's numbers, without a new array)
        given[U_AILERON], given[U_ELEVATOR] = controls.aileron, controls.elevator
        given[U_RUDDER], given[U_THROTTLE] = controls.rudder, controls.throttle
        given[U_BRAKE] = controls.brake
        integrate = interval is not None
        sums = self._no_sums if interval is None else interval.sums
        dt = self.config.dt_s
        found: TruthFields | None = None
        remaining = n
        while remaining > 0:
            start = interval is not None and interval.restarted
            if want_truth and remaining == n:
                taken, outcome, at_end = checked_advance_truth(
                    self._method,
                    self._x,
                    self._x_before,
                    given,
                    self._u,
                    self._a,
                    self._e,
                    dt,
                    remaining,
                    sums,
                    integrate,
                    start,
                    self._clear_alt_m,
                    0 if interval is None else interval.steps,
                )
                found = at_end if outcome == STEP_OK and taken == n else None
            else:
                taken, outcome = checked_advance(
                    self._method,
                    self._x,
                    self._x_before,
                    given,
                    self._u,
                    self._a,
                    self._e,
                    dt,
                    remaining,
                    sums,
                    integrate,
                    start,
                    self._clear_alt_m,
                )
            if outcome == STEP_BAD_CONTROLS:
                values = {f.name: getattr(controls, f.name) for f in fields(controls)}
                bad = ", ".join(f"{k}={v}" for k, v in values.items() if not math.isfinite(v))
                raise InvalidControlsError(f"non-finite controls refused: {bad}")
            if interval is not None:
                interval.steps += taken
                interval.restarted = False
            self._truth = None
            self.steps += taken
            self.time_s = self.steps * dt
            remaining -= taken
            if outcome == STEP_DEPARTED:
                raise NonFiniteStateError(self.time_s + dt)
            if outcome == STEP_CONTACT:
                self._record_contact(self._x_before)
        return found

    def _record_contact(self, x_before: np.ndarray) -> None:
        """Turn the contact of the last step into an event; a crash ends the flight."""
        event = contact.check_contact(x_before, self._x, self._a, self._e, self.aircraft.gear)
        if event is None:
            return
        self.contact_events.append((self.time_s, event))
        if event.crash:
            self.crash = CrashError(self.time_s, event)
            raise self.crash
