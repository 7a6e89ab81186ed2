"""Flight-performance reference figures of JSBSim's c172p at 2450 lb (1111 kg).

The figures are computed with the c172p model that ships in the ``jsbsim`` pip package, so
that our own Cessna model can be compared to it (within 10 %) in a test. Every result is in SI
units; the unit is in each field name.

Loading (``_new_fdm``): empty weight 1500 lb, fuel as in c172p.xml (2 x 100 lb), 375 lb on each
front seat (pilot and co-pilot point masses, x = 36 in), other point masses empty: gross weight
2450 lb, CG x = 40.69 in, y = 0 (2.51 in ahead of the aero reference point at x = 43.2 in).
Fuel is frozen (``propulsion/fuel_freeze``) so the weight stays 2450 lb. Flaps up, standard
atmosphere, no wind, wings level, zero sideslip. The terrain is put 1000 ft below sea level so
that "sea level" is out of ground effect (the c172p's ground effect fades out at 1.1 spans).

Engine: started with ``propulsion/set-running = -1``; that sets mixture 1.0 (full rich). In
JSBSim's piston model, power is proportional to fuel flow times a mixture efficiency, so full
rich is also the best-power mixture at sea level and at 1000 m; the mixture stays at 1.0.

Two trim methods are used:

* JSBSim's own full trim (``FGFDMExec.do_trim(1)``: alpha, throttle, pitch trim, aileron,
  rudder, beta and phi adjusted) for the part-throttle cruise trim (``trim_44mps_1000m``).
* A longitudinal "frozen-state" Newton trim (``_newton_trim``) for everything else. The state is
  set through ``ic/...`` and then frozen (``simulation/models/FGPropagate/enabled = 0``) while
  ``fdm.run()`` steps the engine and propeller at the normal 120 Hz until the RPM is steady;
  the residuals are JSBSim's own body accelerations udot, wdot and qdot. This is needed because
  JSBSim's trim computes thrust with ``FGPropulsion::GetSteadyState``, which integrates the
  propeller RPM with a 0.5 s Euler step; above about 2800 RPM (full throttle at speed) that
  iteration oscillates between two RPMs instead of converging, so JSBSim's trim reports
  nonsense thrust and fails (e.g. at 68 m/s, 1000 m) although the running simulation flies
  that state. The Newton trim agrees with JSBSim's trim where the latter works (see the test).
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import jsbsim
import numpy as np

FT_M = 0.3048
"""Metres per foot."""
KT_MPS = 1852.0 / 3600.0
"""Metres per second per knot."""
LBF_N = 4.4482216152605
"""Newtons per pound-force."""
LB_KG = 0.45359237
"""Kilograms per pound (mass)."""
PSF_PA = LBF_N / FT_M**2
"""Pascals per pound-force per square foot."""
HP_W = 745.69987158227
"""Watts per mechanical horsepower."""
FPM_MPS = FT_M / 60.0
"""Metres per second per foot-per-minute."""

AIRCRAFT = "c172p"
GROSS_WEIGHT_LB = 2450.0
"""Gross weight of every reference case, lb (1111.3 kg)."""
FRONT_SEAT_LB = 375.0
"""Payload on each of the pilot and co-pilot point masses, lb."""
TERRAIN_ELEVATION_FT = -1000.0
"""Terrain elevation under every case, ft MSL: keeps sea-level cases out of ground effect."""
ALPHA_CL_MAX_RAD = 0.28
"""Alpha of CL max in c172p's CLwbh table (CL = 1.47) and its <alphalimits> max, rad."""
STALL_ALT_M = 1000.0
CRUISE_TAS_MPS = 44.0
CRUISE_ALT_M = 1000.0
CLIMB_CAS_KT = 75.0

_PROPAGATE = "simulation/models/FGPropagate/enabled"
_RPM = "propulsion/engine/engine-rpm"
_SETTLE_MAX_STEPS = 12000
_SETTLE_TOL_RPM = 1e-7
"""Engine is steady when the RPM changes by less than this in one 1/120 s step."""
_NEWTON_MAX_ITER = 25


@dataclass(frozen=True)
class TrimResult:
    """A steady, wings-level flight state of c172p and what holds it there.

    Angles in rad; ``elevator_rad`` is JSBSim's ``fcs/elevator-pos-rad`` (positive = trailing
    edge down = nose-down moment; the range is -28 deg to +23 deg).
    """

    alt_msl_m: float
    tas_mps: float
    cas_mps: float
    gamma_rad: float
    climb_rate_mps: float
    throttle: float
    """Throttle position, 0..1."""
    alpha_rad: float
    pitch_rad: float
    elevator_rad: float
    pitch_trim_norm: float
    """``fcs/pitch-trim-cmd-norm``, -1..1 (the trims put the pitch command here)."""
    thrust_n: float
    """Propeller thrust along the shaft (body x), N."""
    drag_n: float
    """Aerodynamic drag (wind axes, positive rearward), N."""
    lift_n: float
    """Aerodynamic lift (wind axes, positive up), N."""
    qbar_pa: float
    """Dynamic pressure, Pa."""
    cl: float
    """Total lift coefficient L / (qbar S), S = 174 ft^2 (16.17 m^2)."""
    engine_rpm: float
    engine_power_w: float
    """Engine brake power (``propulsion/engine/power-hp``), W."""

    @property
    def tas_kt(self) -> float:
        """True airspeed, kt."""
        return self.tas_mps / KT_MPS

    @property
    def climb_rate_fpm(self) -> float:
        """Rate of climb, ft/min."""
        return self.climb_rate_mps / FPM_MPS


@dataclass(frozen=True)
class StallResult:
    """1-g stall point: steady level flight at the alpha of CL max."""

    alt_msl_m: float
    tas_mps: float
    alpha_rad: float
    cl: float
    """Total lift coefficient L / (qbar S) at the stall point, including elevator lift."""
    throttle: float
    """Throttle needed to hold altitude at the stall point, 0..1."""
    trim: TrimResult

    @property
    def tas_kt(self) -> float:
        """True airspeed, kt."""
        return self.tas_mps / KT_MPS


class _QuietLogger(jsbsim.FGLogger):
    """A JSBSim log backend that drops every record (trim failures print otherwise)."""

    def set_level(self, level: jsbsim.LogLevel) -> None:
        """Drop the record's level."""

    def file_location(self, filename: str, line: int) -> None:
        """Drop the record's source location."""

    def message(self, message: str) -> None:
        """Drop the record's text."""

    def format(self, fmt: jsbsim.LogFormat) -> None:
        """Drop the formatting hint."""

    def flush(self) -> None:
        """End the (dropped) record."""


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence JSBSim's console output in this thread, restoring the previous logger after."""
    previous = jsbsim.get_logger()
    jsbsim.set_logger(_QuietLogger())
    try:
        yield
    finally:
        jsbsim.set_logger(previous)


def _new_fdm(alt_msl_m: float) -> jsbsim.FGFDMExec:
    """Load c172p at 2450 lb, engine running, fuel frozen, initialised at ``alt_msl_m`` (m).

    The initial velocity is 40 m/s level; callers overwrite the ``ic/...`` they need.
    """
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    if not fdm.load_model(AIRCRAFT):
        raise RuntimeError(f"JSBSim could not load {AIRCRAFT}")
    fdm["inertia/pointmass-weight-lbs[0]"] = FRONT_SEAT_LB
    fdm["inertia/pointmass-weight-lbs[1]"] = FRONT_SEAT_LB
    for i in (2, 3, 4):
        fdm[f"inertia/pointmass-weight-lbs[{i}]"] = 0.0
    fdm["propulsion/fuel_freeze"] = 1.0
    fdm["ic/terrain-elevation-ft"] = TERRAIN_ELEVATION_FT
    fdm["ic/h-sl-ft"] = alt_msl_m / FT_M
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/vt-fps"] = 40.0 / FT_M
    fdm["ic/gamma-rad"] = 0.0
    fdm["ic/alpha-rad"] = 0.05
    fdm["fcs/throttle-cmd-norm"] = 0.7
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1.0
    weight_lb = fdm["inertia/weight-lbs"]
    if abs(weight_lb - GROSS_WEIGHT_LB) > 1e-6:
        raise RuntimeError(f"c172p weight is {weight_lb} lb, expected {GROSS_WEIGHT_LB} lb")
    return fdm


def _state(fdm: jsbsim.FGFDMExec) -> TrimResult:
    """Read the current flight state of ``fdm`` as a TrimResult (SI units)."""
    lift_n = fdm["forces/fwz-aero-lbs"] * LBF_N
    qbar_pa = fdm["aero/qbar-psf"] * PSF_PA
    return TrimResult(
        alt_msl_m=fdm["position/h-sl-ft"] * FT_M,
        tas_mps=fdm["velocities/vt-fps"] * FT_M,
        cas_mps=fdm["velocities/vc-kts"] * KT_MPS,
        gamma_rad=fdm["flight-path/gamma-rad"],
        climb_rate_mps=fdm["velocities/h-dot-fps"] * FT_M,
        throttle=fdm["fcs/throttle-pos-norm"],
        alpha_rad=fdm["aero/alpha-rad"],
        pitch_rad=fdm["attitude/theta-rad"],
        elevator_rad=fdm["fcs/elevator-pos-rad"],
        pitch_trim_norm=fdm["fcs/pitch-trim-cmd-norm"],
        thrust_n=fdm["propulsion/engine/thrust-lbs"] * LBF_N,
        drag_n=fdm["forces/fwx-aero-lbs"] * LBF_N,
        lift_n=lift_n,
        qbar_pa=qbar_pa,
        cl=lift_n / (qbar_pa * fdm["metrics/Sw-sqft"] * FT_M**2),
        engine_rpm=fdm[_RPM],
        engine_power_w=fdm["propulsion/engine/power-hp"] * HP_W,
    )


def _settle_engine(fdm: jsbsim.FGFDMExec) -> None:
    """Step ``fdm`` with the airframe state frozen until the engine RPM is steady."""
    fdm[_PROPAGATE] = 0.0
    previous = fdm[_RPM]
    for _ in range(_SETTLE_MAX_STEPS):
        fdm.run()
        rpm = fdm[_RPM]
        if abs(rpm - previous) < _SETTLE_TOL_RPM:
            return
        previous = rpm
    raise RuntimeError("c172p engine RPM did not settle")


Setter = Callable[[jsbsim.FGFDMExec, float], None]


def _set_ic(name: str, scale: float = 1.0) -> Setter:
    """Return a setter that writes ``value * scale`` to the property ``name``."""

    def setter(fdm: jsbsim.FGFDMExec, value: float) -> None:
        fdm[name] = value * scale

    return setter


_SET_ALPHA = _set_ic("ic/alpha-rad")
_SET_GAMMA = _set_ic("ic/gamma-rad")
_SET_TAS = _set_ic("ic/vt-fps", 1.0 / FT_M)
_SET_PITCH_TRIM = _set_ic("fcs/pitch-trim-cmd-norm")
_SET_THROTTLE = _set_ic("fcs/throttle-cmd-norm")


@dataclass(frozen=True)
class _Unknown:
    """One unknown of the Newton trim: how to apply it, its start, step sizes and bounds."""

    setter: Setter
    initial: float
    fd_step: float
    """Finite-difference step for the Jacobian."""
    max_change: float
    """Largest change in one Newton iteration."""
    lower: float
    upper: float


def _alpha(initial_rad: float) -> _Unknown:
    """Alpha (rad) as an unknown, kept below alpha of CL max (so never in the stall branch)."""
    return _Unknown(_SET_ALPHA, initial_rad, 1e-4, 0.02, -0.087, ALPHA_CL_MAX_RAD)


def _gamma(initial_rad: float) -> _Unknown:
    """Flight-path angle (rad) as an unknown."""
    return _Unknown(_SET_GAMMA, initial_rad, 1e-4, 0.03, -0.3, 0.3)


def _tas(initial_mps: float) -> _Unknown:
    """True airspeed (m/s) as an unknown."""
    return _Unknown(_SET_TAS, initial_mps, 1e-3, 3.0, 15.0, 100.0)


def _pitch_trim(initial_norm: float) -> _Unknown:
    """Pitch trim command (-1..1) as an unknown."""
    return _Unknown(_SET_PITCH_TRIM, initial_norm, 1e-4, 0.1, -1.0, 1.0)


def _throttle(initial_norm: float) -> _Unknown:
    """Throttle command (0..1) as an unknown."""
    return _Unknown(_SET_THROTTLE, initial_norm, 1e-4, 0.1, 0.0, 1.0)


def _newton_trim(
    alt_msl_m: float,
    fixed: Sequence[tuple[Setter, float]],
    unknowns: Sequence[_Unknown],
) -> TrimResult:
    """Solve udot = wdot = qdot = 0 for three unknowns with the airframe state frozen.

    ``fixed`` lists (setter, value) applied first, in order (e.g. speed, gamma, throttle);
    the three ``unknowns`` are applied after them, in order. Each residual evaluation sets the
    initial conditions, runs ``run_ic`` and then steps the engine at 120 Hz until its RPM is
    steady (``_settle_engine``); the residuals are JSBSim's body accelerations. Newton steps
    use a forward-difference Jacobian, are scaled down to each unknown's ``max_change`` and
    clipped to its bounds. Converged when |udot|, |wdot| < 1e-5 ft/s^2 and |qdot| < 1e-6
    rad/s^2 (JSBSim's own trim tolerance is 1e-3 and 1e-4).
    """
    fdm = _new_fdm(alt_msl_m)
    fdm["fcs/elevator-cmd-norm"] = 0.0
    tolerance = np.array([1e-5, 1e-5, 1e-6])
    fd_step = np.array([u.fd_step for u in unknowns])
    max_change = np.array([u.max_change for u in unknowns])
    lower = np.array([u.lower for u in unknowns])
    upper = np.array([u.upper for u in unknowns])

    def residual(x: np.ndarray) -> np.ndarray:
        for setter, value in fixed:
            setter(fdm, value)
        for unknown, value in zip(unknowns, x, strict=True):
            unknown.setter(fdm, float(value))
        fdm.run_ic()
        _settle_engine(fdm)
        return np.array(
            [
                fdm["accelerations/udot-ft_sec2"],
                fdm["accelerations/wdot-ft_sec2"],
                fdm["accelerations/qdot-rad_sec2"],
            ]
        )

    x = np.array([u.initial for u in unknowns])
    for _ in range(_NEWTON_MAX_ITER):
        r = residual(x)
        if np.all(np.abs(r) < tolerance):
            if fdm["aero/stall-hyst-norm"] != 0.0:
                raise RuntimeError("c172p Newton trim ended on the stalled lift branch")
            return _state(fdm)
        jacobian = np.empty((3, 3))
        for j in range(3):
            dx = np.zeros(3)
            dx[j] = fd_step[j]
            jacobian[:, j] = (residual(x + dx) - r) / fd_step[j]
        delta = np.linalg.solve(jacobian, -r)
        delta /= max(1.0, float(np.max(np.abs(delta) / max_change)))
        x = np.clip(x + delta, lower, upper)
    raise RuntimeError("c172p Newton trim did not converge")


def _jsbsim_trim(alt_msl_m: float, tas_mps: float) -> TrimResult | None:
    """JSBSim's full trim of level flight at ``tas_mps`` (m/s TAS); None if it fails."""
    fdm = _new_fdm(alt_msl_m)
    fdm["ic/vt-fps"] = tas_mps / FT_M
    fdm["ic/gamma-rad"] = 0.0
    fdm.run_ic()
    try:
        fdm.do_trim(1)
    except jsbsim.TrimFailureError:
        return None
    return _state(fdm)


@functools.cache
def trim_level(tas_mps: float, alt_msl_m: float) -> TrimResult:
    """Trim straight-and-level flight at ``tas_mps`` (m/s TAS) and ``alt_msl_m`` (m MSL).

    JSBSim's own full trim (``do_trim(1)``). Raises RuntimeError if it fails: below the stall
    speed, and above about 67 m/s (1000 m) / 68 m/s (sea level), where the engine's RPM
    exceeds about 2780 and JSBSim's steady-state thrust iteration no longer converges.
    """
    with _quiet():
        result = _jsbsim_trim(alt_msl_m, tas_mps)
    if result is None:
        raise RuntimeError(f"JSBSim trim failed at {tas_mps} m/s TAS, {alt_msl_m} m")
    return result


def trim_44mps_1000m() -> TrimResult:
    """Trim straight-and-level flight at 44 m/s TAS, 1000 m MSL (JSBSim's full trim).

    About throttle 0.70, alpha 4.1 deg (0.0715 rad), elevator -1.5 deg.
    """
    return trim_level(CRUISE_TAS_MPS, CRUISE_ALT_M)


@functools.cache
def trim_level_newton(tas_mps: float, alt_msl_m: float) -> TrimResult:
    """Trim level flight at ``tas_mps`` (m/s TAS), ``alt_msl_m`` (m) with the Newton trim.

    Solves alpha, pitch trim and throttle; the cross-check of ``_newton_trim`` against
    JSBSim's trim (``trim_level``).
    """
    with _quiet():
        return _newton_trim(
            alt_msl_m,
            fixed=[(_SET_TAS, tas_mps), (_SET_GAMMA, 0.0)],
            unknowns=[_alpha(0.06), _pitch_trim(0.0), _throttle(0.7)],
        )


@functools.cache
def stall_speed(alt_msl_m: float = STALL_ALT_M) -> StallResult:
    """1-g, power-on stall speed at ``alt_msl_m`` (m MSL).

    Definition: the TAS of steady, straight, level flight at alpha = alpha of CL max
    (``ALPHA_CL_MAX_RAD`` = 0.28 rad = 16.0 deg, the peak of c172p's CLwbh table, CL 1.47),
    flaps up, with the throttle set to hold altitude (about 0.87) and the elevator to hold
    pitch. Solved for TAS, throttle and pitch trim by the Newton trim. Lift includes elevator
    lift (CLde * de, negative here) and the thrust's share of the weight (T sin alpha), as in
    any power-on stall. This equals the lowest TAS at which JSBSim's own level trim still
    converges (its alpha is bounded by c172p's <alphalimits> max, also 0.28 rad); see
    ``lowest_trimmable_tas_mps``.
    """
    with _quiet():
        trim = _newton_trim(
            alt_msl_m,
            fixed=[(_SET_ALPHA, ALPHA_CL_MAX_RAD), (_SET_GAMMA, 0.0)],
            unknowns=[_tas(30.0), _pitch_trim(-0.3), _throttle(0.85)],
        )
    return StallResult(
        alt_msl_m=trim.alt_msl_m,
        tas_mps=trim.tas_mps,
        alpha_rad=trim.alpha_rad,
        cl=trim.cl,
        throttle=trim.throttle,
        trim=trim,
    )


def stall_speed_1000m() -> StallResult:
    """1-g power-on stall at 1000 m MSL (definition in ``stall_speed``), about 28.8 m/s TAS."""
    return stall_speed(STALL_ALT_M)


@functools.cache
def lowest_trimmable_tas_mps(alt_msl_m: float = STALL_ALT_M, resolution_mps: float = 0.01) -> float:
    """Lowest TAS (m/s) at which JSBSim's own level full trim converges at ``alt_msl_m`` (m).

    Bisection between 20 m/s (fails) and 40 m/s (converges) to ``resolution_mps``; returns the
    converging end. A cross-check of ``stall_speed``.
    """
    low, high = 20.0, 40.0
    with _quiet():
        if _jsbsim_trim(alt_msl_m, low) is not None or _jsbsim_trim(alt_msl_m, high) is None:
            raise RuntimeError("lowest_trimmable_tas_mps: bracket does not straddle the stall")
        while high - low > resolution_mps:
            mid = 0.5 * (low + high)
            if _jsbsim_trim(alt_msl_m, mid) is None:
                low = mid
            else:
                high = mid
    return high


@functools.cache
def max_level_speed(alt_msl_m: float) -> TrimResult:
    """Maximum level-flight speed at full throttle at ``alt_msl_m`` (m MSL).

    Definition: the TAS of steady, straight, level flight with throttle 1.0 (mixture full
    rich), found by the Newton trim for TAS, alpha and pitch trim. No RPM limit is applied: the
    fixed-pitch propeller then turns well above the 2700 RPM redline (see ``engine_rpm``).
    """
    with _quiet():
        return _newton_trim(
            alt_msl_m,
            fixed=[(_SET_GAMMA, 0.0), (_SET_THROTTLE, 1.0)],
            unknowns=[_tas(70.0), _alpha(0.0), _pitch_trim(0.1)],
        )


def max_level_speed_1000m() -> TrimResult:
    """Maximum level speed at full throttle, 1000 m MSL (see ``max_level_speed``)."""
    return max_level_speed(1000.0)


def max_level_speed_sea_level() -> TrimResult:
    """Maximum level speed at full throttle, sea level (see ``max_level_speed``)."""
    return max_level_speed(0.0)


@functools.cache
def climb_full_throttle(cas_kt: float, alt_msl_m: float) -> TrimResult:
    """Steady straight climb at full throttle at ``cas_kt`` (kt CAS) and ``alt_msl_m`` (m MSL).

    Definition: throttle 1.0 (mixture full rich), calibrated airspeed held; the Newton trim
    solves flight-path angle, alpha and pitch trim. ``climb_rate_mps`` is JSBSim's h-dot
    (= TAS sin gamma in still air).
    """

    def set_cas(fdm: jsbsim.FGFDMExec, value: float) -> None:
        fdm["ic/vc-kts"] = value

    with _quiet():
        return _newton_trim(
            alt_msl_m,
            fixed=[(set_cas, cas_kt), (_SET_THROTTLE, 1.0)],
            unknowns=[_gamma(0.06), _alpha(0.08), _pitch_trim(0.0)],
        )


def climb_75kcas_1000m() -> TrimResult:
    """Full-throttle climb at 75 KCAS, 1000 m MSL; ``climb_rate_mps`` (see climb_full_throttle)."""
    return climb_full_throttle(CLIMB_CAS_KT, 1000.0)


def climb_75kcas_sea_level() -> TrimResult:
    """Full-throttle climb at 75 KCAS, sea level; ``climb_rate_mps`` (see climb_full_throttle)."""
    return climb_full_throttle(CLIMB_CAS_KT, 0.0)


@functools.cache
def static_thrust_n(tas_mps: float, alt_msl_m: float, throttle: float = 1.0) -> float:
    """Steady propeller thrust (N) at ``tas_mps`` (m/s TAS along the shaft), ``alt_msl_m`` (m).

    Measured by holding the airframe (alpha 0, level, ``FGPropagate`` disabled) and stepping
    the engine at 120 Hz with ``throttle`` (0..1), mixture full rich, until its RPM is steady;
    returns ``propulsion/engine/thrust-lbs`` in N.
    """
    with _quiet():
        fdm = _new_fdm(alt_msl_m)
        fdm["ic/vt-fps"] = tas_mps / FT_M
        fdm["ic/alpha-rad"] = 0.0
        fdm["fcs/throttle-cmd-norm"] = throttle
        fdm.run_ic()
        _settle_engine(fdm)
        return fdm["propulsion/engine/thrust-lbs"] * LBF_N


@functools.cache
def free_flight(trim: TrimResult, duration_s: float) -> TrimResult:
    """Fly c172p freely for ``duration_s`` (s) from ``trim`` with the controls held; end state.

    Re-creates the longitudinal state of ``trim`` (altitude, TAS, alpha, gamma, pitch trim,
    throttle; wings level, lateral controls neutral), settles the engine with the airframe
    frozen, then integrates at 120 Hz. Propeller torque is not trimmed out, so the aircraft
    slowly rolls (about 1 deg/s); keep ``duration_s`` near 1 s to check that ``trim`` is an
    equilibrium of the running simulation.
    """
    with _quiet():
        fdm = _new_fdm(trim.alt_msl_m)
        fdm["ic/vt-fps"] = trim.tas_mps / FT_M
        fdm["ic/gamma-rad"] = trim.gamma_rad
        fdm["ic/alpha-rad"] = trim.alpha_rad
        fdm["fcs/elevator-cmd-norm"] = 0.0
        fdm["fcs/pitch-trim-cmd-norm"] = trim.pitch_trim_norm
        fdm["fcs/throttle-cmd-norm"] = trim.throttle
        fdm.run_ic()
        _settle_engine(fdm)
        fdm[_PROPAGATE] = 1.0
        fdm.run_ic()
        for _ in range(round(duration_s / fdm.get_delta_t())):
            fdm.run()
        return _state(fdm)


@functools.cache
def step_time_us(n_steps: int = 20000) -> float:
    """Mean wall-clock time of one ``fdm.run()`` of c172p in cruise, microseconds.

    Cruise: trimmed level flight at 44 m/s TAS, 1000 m (``trim_44mps_1000m``'s state), default
    dt 1/120 s, free flight; 100 warm-up steps, then ``n_steps`` timed steps.
    """
    with _quiet():
        fdm = _new_fdm(CRUISE_ALT_M)
        fdm["ic/vt-fps"] = CRUISE_TAS_MPS / FT_M
        fdm.run_ic()
        fdm.do_trim(1)
        for _ in range(100):
            fdm.run()
        start = time.perf_counter()
        for _ in range(n_steps):
            fdm.run()
        elapsed_s = time.perf_counter() - start
    return elapsed_s / n_steps * 1e6


def _deg(angle_rad: float) -> float:
    """Convert rad to deg (for the summary)."""
    return math.degrees(angle_rad)


def summary() -> str:
    """Return all reference figures as readable text (for reports; not used by tests)."""
    lines = []
    t = trim_44mps_1000m()
    lines.append(
        f"trim 44 m/s 1000 m: throttle {t.throttle:.4f} alpha {_deg(t.alpha_rad):.3f} deg "
        f"elevator {_deg(t.elevator_rad):.3f} deg thrust {t.thrust_n:.1f} N drag {t.drag_n:.1f} N"
        f" rpm {t.engine_rpm:.0f} power {t.engine_power_w / 1000:.2f} kW"
    )
    s = stall_speed_1000m()
    lines.append(
        f"stall 1000 m: {s.tas_mps:.3f} m/s = {s.tas_kt:.2f} KTAS alpha {_deg(s.alpha_rad):.3f} deg"
        f" CL {s.cl:.4f} throttle {s.throttle:.4f} elevator {_deg(s.trim.elevator_rad):.2f} deg"
    )
    for name, r in (
        ("1000 m", max_level_speed_1000m()),
        ("sea level", max_level_speed_sea_level()),
    ):
        lines.append(
            f"max level speed {name}: {r.tas_mps:.3f} m/s = {r.tas_kt:.2f} KTAS alpha "
            f"{_deg(r.alpha_rad):.3f} deg rpm {r.engine_rpm:.0f} thrust {r.thrust_n:.1f} N"
            f" drag {r.drag_n:.1f} N power {r.engine_power_w / 1000:.2f} kW"
        )
    for name, r in (("1000 m", climb_75kcas_1000m()), ("sea level", climb_75kcas_sea_level())):
        lines.append(
            f"climb 75 KCAS {name}: {r.climb_rate_mps:.3f} m/s = {r.climb_rate_fpm:.1f} fpm "
            f"gamma {_deg(r.gamma_rad):.3f} deg TAS {r.tas_mps:.3f} m/s alpha "
            f"{_deg(r.alpha_rad):.3f} deg rpm {r.engine_rpm:.0f} thrust {r.thrust_n:.1f} N"
            f" drag {r.drag_n:.1f} N"
        )
    lines.append(f"step time: {step_time_us():.2f} us")
    return "\n".join(lines)
