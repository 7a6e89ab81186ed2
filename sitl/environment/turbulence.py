"""Dryden turbulence of MIL-F-8785C (and MIL-HDBK-1797), sampled exactly at a fixed step.

The aircraft flies at airspeed V through a frozen field of turbulence (Taylor's
hypothesis), so a spatial frequency Ω [rad/m] is felt at ω = Ω V [rad/s]. The three
linear gust velocities, in the turbulence frame (see ``gust_to_ned``), are:

    u_g  horizontal, along the air-relative velocity    [m/s]
    v_g  horizontal, 90 deg to the right of it          [m/s]
    w_g  down                                           [m/s]

Their one-sided spectra (∫_0^∞ Φ(ω) dω = σ², ω in rad/s) are the Dryden forms of
MIL-F-8785C sec. 3.7 (also MIL-HDBK-1797), written in time frequency:

    Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²)
    Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω / V)²) / (1 + (L_v ω / V)²)²   (w alike)

Forming filters (T = L / V), driven by unit white noise ξ of two-sided spectral
density 1 (E[ξ(t) ξ(t + τ)] = δ(τ)):

    u:    sqrt(2 T) / (1 + T s)                      (first order)
    v, w: sqrt(T) (1 + √3 T s) / (1 + T s)²          (second order)

each of unit variance, then scaled by σ. The second-order filter is the cascade
x1' = (-x1 + sqrt(2 T) ξ) / T, x2' = (x1 - x2) / T with output
(√3 x1 + (1 - √3) x2) / √2, whose stationary covariance is P = [[1, 1/2], [1/2, 1/2]]
for every T. The state is advanced with the exact solution over one step dt
(transition matrix exp(A dt) and the exact noise covariance Q = P - Φ P Φᵀ, drawn
through its Cholesky factor), so the sampled sequence has exactly the Dryden
autocorrelation at the sample instants, and exactly variance σ², at any dt. Because P
does not depend on T, the normalised state stays stationary when the altitude or the
airspeed (and so T) change from one step to the next; the intensities σ then enter
only as output gains (a choice of ours).

Scale lengths and intensities against the height h above ground (MIL-F-8785C sec. 3.7,
figs 7, 10 and 11; MIL-HDBK-1797 writes the same spectra with L_v, L_w halved and
2 L_v, 2 L_w in the formulas, which is the same turbulence):

* low altitude, h < 1000 ft (h floored at 10 ft): W20 = wind at 20 ft,
  σ_w = 0.1 W20, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4,
  L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2   (h, L in ft);
* medium/high altitude, h >= 2000 ft: isotropic, L_u = L_v = L_w = 1750 ft and
  σ_u = σ_v = σ_w from the probability-of-exceedance chart (fig. 7);
* in between: σ and L linearly interpolated between the low-altitude values at
  1000 ft and the high-altitude values at 2000 ft.

The chart values are MIL-F-8785C fig. 7 as digitised in JSBSim (src/models/atmosphere/
FGWinds.cpp, ``POE_Table``; light = exceedance 1e-2, moderate = 1e-3, severe = 1e-5,
JSBSim's severity indices 3, 4 and 6), linearly interpolated in altitude.
"""

import math

import numpy as np

from sitl.compile.jit import kernel
from sitl.constants import FOOT_M, KNOT_MPS

TURBULENCE_LIGHT = 0
TURBULENCE_MODERATE = 1
TURBULENCE_SEVERE = 2
TURBULENCE_INTENSITIES = {
    "light": TURBULENCE_LIGHT,
    "moderate": TURBULENCE_MODERATE,
    "severe": TURBULENCE_SEVERE,
}

# Wind speed at 20 ft for light / moderate / severe turbulence [kt]: MIL-F-8785C fig. 11.
W20_KT = (15.0, 30.0, 45.0)
# sigma_w = 0.1 W20 at low altitude [-]: MIL-F-8785C sec. 3.7, low-altitude model.
SIGMA_W_PER_W20 = 0.1
# Low-altitude height law (0.177 + 0.000823 h): MIL-F-8785C figs 10 and 11 (h in ft).
LOW_ALTITUDE_A = 0.177  # [-]
LOW_ALTITUDE_B_PER_FT = 0.000823  # [1/ft]
LOW_ALTITUDE_SIGMA_EXPONENT = 0.4  # sigma_u / sigma_w = 1 / (a + b h)^0.4
LOW_ALTITUDE_SCALE_EXPONENT = 1.2  # L_u = h / (a + b h)^1.2
# Height bands [ft]: MIL-F-8785C sec. 3.7 and MIL-HDBK-1797 (interpolated between).
MIN_HEIGHT_FT = 10.0  # the low-altitude laws are floored here
LOW_ALTITUDE_TOP_FT = 1000.0
HIGH_ALTITUDE_BOTTOM_FT = 2000.0
# Dryden scale length at medium/high altitude [ft]: MIL-F-8785C sec. 3.7.2.1.
HIGH_ALTITUDE_SCALE_FT = 1750.0

# MIL-F-8785C fig. 7, horizontal (= vertical) turbulence intensity [ft/s] against altitude
# [ft], as digitised in JSBSim FGWinds.cpp (rows 1e-2, 1e-3 and 1e-5 exceedance). Beyond
# the last altitude the last value is held.
EXCEEDANCE_ALTITUDE_FT = (
    500.0,
    1750.0,
    3750.0,
    7500.0,
    15000.0,
    25000.0,
    35000.0,
    45000.0,
    55000.0,
    65000.0,
    75000.0,
    80000.0,
)
EXCEEDANCE_SIGMA_FTPS = (
    (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),  # light, 1e-2
    (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),  # moderate, 1e-3
    (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),  # severe, 1e-5
)
_N_EXCEEDANCE = len(EXCEEDANCE_ALTITUDE_FT)

# Below this airspeed [m/s] the filters run as if at it: the frozen-field model has no
# meaning for an aircraft at rest, and T = L / V must stay finite (a choice of ours).
MIN_AIRSPEED_MPS = 1.0

# Normal deviates drawn from the generator at a time, per state (5 per step).
NOISE_CHUNK_STEPS = 4096
_N_FILTER_STATES = 5  # u; v1, v2; w1, w2
_SQRT3 = math.sqrt(3.0)
_SQRT_HALF = math.sqrt(0.5)
# Below this argument P(n, x) is summed as a series: 1 - exp(-x) sum_{k<n} x^k / k!
# loses digits to cancellation for small x.
_GAMMA_SERIES_BELOW = 0.5
_GAMMA_SERIES_TOLERANCE = 1e-17  # relative size of the last term kept (below 1 ulp)


@kernel
def _exceedance_sigma_ftps(alt_ft: float, intensity: int) -> float:
    """Fig. 7 intensity [ft/s] at an altitude [ft], linear between the chart's points."""
    row = EXCEEDANCE_SIGMA_FTPS[intensity]
    if alt_ft <= EXCEEDANCE_ALTITUDE_FT[0]:
        return row[0]
    for i in range(1, _N_EXCEEDANCE):
        if alt_ft <= EXCEEDANCE_ALTITUDE_FT[i]:
            h0 = EXCEEDANCE_ALTITUDE_FT[i - 1]
            f = (alt_ft - h0) / (EXCEEDANCE_ALTITUDE_FT[i] - h0)
            return row[i - 1] + f * (row[i] - row[i - 1])
    return row[_N_EXCEEDANCE - 1]


@kernel
def dryden_parameters(
    alt_agl_m: float, intensity: int
) -> tuple[float, float, float, float, float, float]:
    """Intensities and scale lengths at a height above ground [m] for an intensity code.

    Returns (σ_u, σ_v, σ_w [m/s], L_u, L_v, L_w [m]), MIL-F-8785C conventions (module
    docstring).
    """
    h_ft = max(alt_agl_m / FOOT_M, MIN_HEIGHT_FT)
    w20_ftps = W20_KT[intensity] * KNOT_MPS / FOOT_M
    sigma_low_w = SIGMA_W_PER_W20 * w20_ftps
    if h_ft < LOW_ALTITUDE_TOP_FT:
        law = LOW_ALTITUDE_A + LOW_ALTITUDE_B_PER_FT * h_ft
        sigma_uv = sigma_low_w / law**LOW_ALTITUDE_SIGMA_EXPONENT
        scale_uv = h_ft / law**LOW_ALTITUDE_SCALE_EXPONENT
        return (
            sigma_uv * FOOT_M,
            sigma_uv * FOOT_M,
            sigma_low_w * FOOT_M,
            scale_uv * FOOT_M,
            scale_uv * FOOT_M,
            h_ft * FOOT_M,
        )
    if h_ft < HIGH_ALTITUDE_BOTTOM_FT:
        # at 1000 ft the low-altitude laws are isotropic: sigma_u = sigma_w, L_u = L_w = h
        f = (h_ft - LOW_ALTITUDE_TOP_FT) / (HIGH_ALTITUDE_BOTTOM_FT - LOW_ALTITUDE_TOP_FT)
        sigma_high = _exceedance_sigma_ftps(HIGH_ALTITUDE_BOTTOM_FT, intensity)
        sigma = sigma_low_w + f * (sigma_high - sigma_low_w)
        scale = LOW_ALTITUDE_TOP_FT + f * (HIGH_ALTITUDE_SCALE_FT - LOW_ALTITUDE_TOP_FT)
    else:
        sigma = _exceedance_sigma_ftps(h_ft, intensity)
        scale = HIGH_ALTITUDE_SCALE_FT
    sigma_m, scale_m = sigma * FOOT_M, scale * FOOT_M
    return sigma_m, sigma_m, sigma_m, scale_m, scale_m, scale_m


@kernel
def _lower_gamma_regularized(n: int, x: float) -> float:
    """P(n, x) = 1 - exp(-x) Σ_{k<n} x^k / k! for an integer n >= 1 and x >= 0.

    The probability that a Poisson count of mean x reaches n; summed as the series
    exp(-x) Σ_{k>=n} x^k / k! for small x, where the closed form cancels.
    """
    if n == 1:
        return -math.expm1(-x)
    if x >= _GAMMA_SERIES_BELOW:
        term = 1.0
        total = 1.0
        for k in range(1, n):
            term *= x / k
            total += term
        return 1.0 - math.exp(-x) * total
    term = 1.0
    for k in range(1, n + 1):
        term *= x / k
    total = 0.0
    k = n
    while True:
        total += term
        k += 1
        term *= x / k
        if term <= _GAMMA_SERIES_TOLERANCE * total:
            break
    return math.exp(-x) * total


@kernel
def _advance_first_order(x: np.ndarray, i: int, eps: float, n0: float) -> None:
    """Advance the unit-variance first-order state x[i] by dt = eps T (exact)."""
    x[i] = math.exp(-eps) * x[i] + math.sqrt(-math.expm1(-2.0 * eps)) * n0


@kernel
def _advance_second_order(x: np.ndarray, i: int, eps: float, n0: float, n1: float) -> None:
    """Advance the cascade (x[i], x[i+1]) by dt = eps T: exp(A dt) and exact noise.

    With a = 1/T, A = [[-a, 0], [a, -a]], exp(A dt) = e^-eps [[1, 0], [eps, 1]], and the
    noise covariance Q = 2 ∫_0^eps e^-2s [[1, s], [s, s²]] ds =
    [[P(1, 2 eps), P(2, 2 eps) / 2], [P(2, 2 eps) / 2, P(3, 2 eps) / 2]].
    """
    decay = math.exp(-eps)
    q11 = _lower_gamma_regularized(1, 2.0 * eps)
    q12 = 0.5 * _lower_gamma_regularized(2, 2.0 * eps)
    q22 = 0.5 * _lower_gamma_regularized(3, 2.0 * eps)
    l11 = math.sqrt(q11)
    l21 = q12 / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
    x1, x2 = x[i], x[i + 1]
    x[i] = decay * x1 + l11 * n0
    x[i + 1] = decay * (eps * x1 + x2) + l21 * n0 + l22 * n1


@kernel
def _output(
    x: np.ndarray, sigma_u: float, sigma_v: float, sigma_w: float
) -> tuple[float, float, float]:
    """The gust velocities (u_g, v_g, w_g) [m/s] of the normalised state."""
    c1 = _SQRT3 * _SQRT_HALF
    c2 = (1.0 - _SQRT3) * _SQRT_HALF
    return (
        sigma_u * x[0],
        sigma_v * (c1 * x[1] + c2 * x[2]),
        sigma_w * (c1 * x[3] + c2 * x[4]),
    )


@kernel
def dryden_output(x: np.ndarray, alt_agl_m: float, intensity: int) -> tuple[float, float, float]:
    """The gust velocities (u_g, v_g, w_g) [m/s] of the state x at a height [m]."""
    sigma_u, sigma_v, sigma_w, _, _, _ = dryden_parameters(alt_agl_m, intensity)
    return _output(x, sigma_u, sigma_v, sigma_w)


@kernel
def dryden_step(
    x: np.ndarray,
    noise: np.ndarray,
    row: int,
    alt_agl_m: float,
    airspeed_mps: float,
    intensity: int,
    dt_s: float,
) -> tuple[float, float, float]:
    """Advance the state x (5) by dt_s with noise[row] (5 unit normals); the new gusts.

    Returns (u_g, v_g, w_g) [m/s] at the height alt_agl_m [m] and airspeed [m/s].
    """
    sigma_u, sigma_v, sigma_w, scale_u, scale_v, scale_w = dryden_parameters(alt_agl_m, intensity)
    distance_m = dt_s * max(airspeed_mps, MIN_AIRSPEED_MPS)  # flown through the field
    _advance_first_order(x, 0, distance_m / scale_u, noise[row, 0])
    _advance_second_order(x, 1, distance_m / scale_v, noise[row, 1], noise[row, 2])
    _advance_second_order(x, 3, distance_m / scale_w, noise[row, 3], noise[row, 4])
    return _output(x, sigma_u, sigma_v, sigma_w)


@kernel
def _dryden_run(
    x: np.ndarray,
    noise: np.ndarray,
    first_row: int,
    n_steps: int,
    alt_agl_m: float,
    airspeed_mps: float,
    intensity: int,
    dt_s: float,
    out: np.ndarray,
    first_out: int,
) -> None:
    """n_steps of dryden_step at a constant height and airspeed, into out[first_out:]."""
    for k in range(n_steps):
        u, v, w = dryden_step(x, noise, first_row + k, alt_agl_m, airspeed_mps, intensity, dt_s)
        out[first_out + k, 0] = u
        out[first_out + k, 1] = v
        out[first_out + k, 2] = w


@kernel
def gust_to_ned(
    u_g_mps: float, v_g_mps: float, w_g_mps: float, track_rad: float
) -> tuple[float, float, float]:
    """Turbulence-frame gusts (u along the track, v to its right, w down) -> NED [m/s].

    track_rad is the bearing of the horizontal air-relative velocity, clockwise from
    true north [rad] (the heading, when there is no sideslip).
    """
    c, s = math.cos(track_rad), math.sin(track_rad)
    return c * u_g_mps - s * v_g_mps, s * u_g_mps + c * v_g_mps, w_g_mps


class DrydenTurbulence:
    """A seeded Dryden turbulence generator at a fixed step.

    ``intensity`` is "light", "moderate" or "severe"; ``seed`` (an integer >= 0) keys a
    numpy PCG64 generator through a SeedSequence, so one seed gives one sequence bit for
    bit; ``dt_s`` [s] is the step every ``step`` call advances. The filter state starts
    as a draw from its stationary distribution, so there is no start-up transient.
    """

    def __init__(self, intensity: str, seed: int, dt_s: float) -> None:
        """Check the arguments, seed the generator and draw the initial state."""
        if intensity not in TURBULENCE_INTENSITIES:
            raise ValueError(
                f"unknown turbulence intensity {intensity!r} "
                f"(known: {', '.join(TURBULENCE_INTENSITIES)})"
            )
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be a positive number of seconds, got {dt_s}")
        self.intensity = intensity
        self.seed = int(seed)
        self.dt_s = float(dt_s)
        self._code = TURBULENCE_INTENSITIES[intensity]
        self._rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed)))
        n = self._rng.standard_normal(_N_FILTER_STATES)
        # stationary draw: x_u ~ N(0, 1); (x1, x2) ~ N(0, [[1, 1/2], [1/2, 1/2]])
        self._x = np.array(
            [n[0], n[1], 0.5 * (n[1] + n[2]), n[3], 0.5 * (n[3] + n[4])], dtype=np.float64
        )
        self._noise = np.empty((NOISE_CHUNK_STEPS, _N_FILTER_STATES))
        self._row = NOISE_CHUNK_STEPS  # empty: the first step draws a chunk

    def _refill(self) -> None:
        """Draw the next chunk of unit normals."""
        self._noise = self._rng.standard_normal((NOISE_CHUNK_STEPS, _N_FILTER_STATES))
        self._row = 0

    def step(self, alt_agl_m: float, airspeed_mps: float) -> tuple[float, float, float]:
        """Advance one dt_s at a height above ground [m] and airspeed [m/s].

        Returns the new (u_g, v_g, w_g) [m/s] in the turbulence frame (module docstring).
        """
        if self._row == NOISE_CHUNK_STEPS:
            self._refill()
        gust = dryden_step(
            self._x, self._noise, self._row, alt_agl_m, airspeed_mps, self._code, self.dt_s
        )
        self._row += 1
        return gust

    def current(self, alt_agl_m: float) -> tuple[float, float, float]:
        """The present (u_g, v_g, w_g) [m/s] at a height [m], without advancing."""
        return dryden_output(self._x, alt_agl_m, self._code)

    def sample(self, n_steps: int, alt_agl_m: float, airspeed_mps: float) -> np.ndarray:
        """n_steps calls of ``step`` at a constant height and airspeed, as an (n, 3) array."""
        out = np.empty((n_steps, 3))
        done = 0
        while done < n_steps:
            if self._row == NOISE_CHUNK_STEPS:
                self._refill()
            m = min(n_steps - done, NOISE_CHUNK_STEPS - self._row)
            _dryden_run(
                self._x,
                self._noise,
                self._row,
                m,
                alt_agl_m,
                airspeed_mps,
                self._code,
                self.dt_s,
                out,
                done,
            )
            self._row += m
            done += m
        return out
