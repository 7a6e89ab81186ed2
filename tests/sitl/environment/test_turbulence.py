"""Dryden turbulence: MIL-F-8785C parameters, spectra, variances, exactness at any step.

Spectral convention: one-sided in angular frequency, Φ(ω) on ω >= 0 [rad/s] with
∫_0^∞ Φ(ω) dω = σ² (checked below for the analytic forms). The estimate is Welch's,
written out with numpy: Hann windows of 8192 samples, half overlapping, |FFT|² scaled
by 2 dt / Σ w² (one-sided, per Hz) and divided by 2π (per rad/s).
"""

import itertools
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from sitl.constants import FOOT_M, KNOT_MPS
from sitl.environment import turbulence
from sitl.environment.turbulence import (
    TURBULENCE_LIGHT,
    TURBULENCE_MODERATE,
    TURBULENCE_SEVERE,
    DrydenTurbulence,
    dryden_parameters,
    gust_to_ned,
)

H_LOW_M = 500.0 * FOOT_M  # 152.4 m, low-altitude model
AIRSPEED_MPS = 50.0
DT_S = 0.02
N_SPECTRUM = 2**21  # 11.6 h of flight: about 330 independent estimates in 0.1-0.2 rad/s
WELCH_SEGMENT = 8192
OCTAVE_EDGES_RADPS = (0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 5.0)
BAND_TOLERANCE = 0.15  # measured worst case over 12 seeds: 6.5 %
SIGMA_TOLERANCE = 0.10


def phi_u(omega: np.ndarray, sigma: float, scale: float, speed: float) -> np.ndarray:
    """Dryden longitudinal spectrum, one-sided, per rad/s."""
    return sigma**2 * (2.0 * scale / (math.pi * speed)) / (1.0 + (scale * omega / speed) ** 2)


def phi_vw(omega: np.ndarray, sigma: float, scale: float, speed: float) -> np.ndarray:
    """Dryden lateral / vertical spectrum, one-sided, per rad/s."""
    x = (scale * omega / speed) ** 2
    return sigma**2 * (scale / (math.pi * speed)) * (1.0 + 3.0 * x) / (1.0 + x) ** 2


def welch(x: np.ndarray, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD per rad/s at the FFT frequencies [rad/s], DC and Nyquist left out."""
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)  # periodic Hann
    starts = range(0, len(x) - n + 1, n // 2)
    segments = np.stack([x[s : s + n] for s in starts]) * window
    power = (np.abs(np.fft.rfft(segments, axis=1)) ** 2).mean(axis=0)
    psd_per_hz = power * 2.0 * dt / np.sum(window**2)
    omega = 2.0 * np.pi * np.fft.rfftfreq(n, dt)
    return omega[1:-1], psd_per_hz[1:-1] / (2.0 * np.pi)


def band_ratios(x: np.ndarray, model: np.ndarray, omega: np.ndarray) -> list[float]:
    """Mean estimated PSD over the mean model PSD in each octave band."""
    ratios = []
    for lo, hi in itertools.pairwise(OCTAVE_EDGES_RADPS):
        in_band = (omega >= lo) & (omega < hi)
        ratios.append(float(x[in_band].mean() / model[in_band].mean()))
    return ratios


@pytest.fixture(scope="module")
def moderate_low() -> np.ndarray:
    return DrydenTurbulence("moderate", seed=8785, dt_s=DT_S).sample(
        N_SPECTRUM, H_LOW_M, AIRSPEED_MPS
    )


# --- the MIL-F-8785C parameters ------------------------------------------------------


def test_low_altitude_parameters_by_hand():
    # h = 500 ft, moderate: W20 = 30 kt, sigma_w = 3 kt = 1.54333 m/s;
    # 0.177 + 0.000823 * 500 = 0.5885; 0.5885^0.4 = 0.808907, 0.5885^1.2 = 0.529293
    su, sv, sw, lu, lv, lw = dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)
    assert sw == pytest.approx(3.0 * KNOT_MPS, rel=1e-12)
    assert su == pytest.approx(1.54333 / 0.808907, rel=1e-5)  # 1.90792 m/s
    assert sv == su
    assert lw == pytest.approx(H_LOW_M, rel=1e-12)
    assert lu == pytest.approx(500.0 / 0.529293 * FOOT_M, rel=1e-5)  # 944.66 ft = 287.93 m
    assert lv == lu


def test_low_altitude_height_floor_at_10_ft():
    floor = dryden_parameters(10.0 * FOOT_M, TURBULENCE_LIGHT)
    assert dryden_parameters(0.0, TURBULENCE_LIGHT) == floor
    assert dryden_parameters(-5.0, TURBULENCE_LIGHT) == floor
    assert floor[5] == pytest.approx(10.0 * FOOT_M)
    assert dryden_parameters(20.0 * FOOT_M, TURBULENCE_LIGHT)[5] == pytest.approx(20 * FOOT_M)


def test_low_altitude_intensities_are_one_tenth_of_w20():
    for code, w20_kt in (
        (TURBULENCE_LIGHT, 15),
        (TURBULENCE_MODERATE, 30),
        (TURBULENCE_SEVERE, 45),
    ):
        assert dryden_parameters(H_LOW_M, code)[2] == pytest.approx(0.1 * w20_kt * KNOT_MPS)


def test_isotropic_at_1000_ft_and_continuous_there():
    below = dryden_parameters(999.999 * FOOT_M, TURBULENCE_SEVERE)
    at = dryden_parameters(1000.0 * FOOT_M, TURBULENCE_SEVERE)
    np.testing.assert_allclose(below, at, rtol=1e-5)
    assert at[0] == pytest.approx(at[2]) and at[3] == pytest.approx(at[5])
    assert at[5] == pytest.approx(1000.0 * FOOT_M)
    assert at[2] == pytest.approx(4.5 * KNOT_MPS)  # 0.1 * 45 kt


def test_high_altitude_chart_values():
    # MIL-F-8785C fig. 7 (JSBSim's digitisation), linear in altitude: moderate (1e-3) at
    # 5000 ft between 10.6 (3750 ft) and 10.1 (7500 ft) ft/s; severe (1e-5) at 30000 ft
    # between 20.0 and 16.0; light (1e-2) at 40000 ft between 0.4 and 0.0; none above.
    cases = (
        (5000.0, TURBULENCE_MODERATE, 10.6 - 0.5 / 3.0),
        (30000.0, TURBULENCE_SEVERE, 18.0),
        (40000.0, TURBULENCE_LIGHT, 0.2),
        (90000.0, TURBULENCE_LIGHT, 0.0),
        (90000.0, TURBULENCE_SEVERE, 5.1),
    )
    for alt_ft, code, sigma_ftps in cases:
        su, sv, sw, lu, lv, lw = dryden_parameters(alt_ft * FOOT_M, code)
        assert su == sv == sw == pytest.approx(sigma_ftps * FOOT_M, abs=1e-12)
        assert lu == lv == lw == pytest.approx(1750.0 * FOOT_M)


def test_interpolated_between_1000_and_2000_ft():
    # moderate: 0.1 * 30 kt = 5.06343 ft/s at 1000 ft; 9.6 + 0.125 * 1.0 = 9.725 ft/s at
    # 2000 ft (chart between 1750 and 3750 ft); halfway at 1500 ft, L = 1375 ft
    sigma_low_ftps = 3.0 * KNOT_MPS / FOOT_M
    su, _, sw, lu, _, lw = dryden_parameters(1500.0 * FOOT_M, TURBULENCE_MODERATE)
    assert su == sw == pytest.approx(0.5 * (sigma_low_ftps + 9.725) * FOOT_M)
    assert lu == lw == pytest.approx(1375.0 * FOOT_M)
    at_2000 = dryden_parameters(2000.0 * FOOT_M, TURBULENCE_MODERATE)
    just_below = dryden_parameters(1999.999 * FOOT_M, TURBULENCE_MODERATE)
    assert at_2000[0] == pytest.approx(9.725 * FOOT_M)
    np.testing.assert_allclose(just_below, at_2000, rtol=1e-5)


def test_analytic_spectra_integrate_to_variance():
    omega = np.geomspace(1e-7, 1e7, 400_001)
    for phi in (phi_u, phi_vw):
        area = np.trapezoid(phi(omega, 1.7, 300.0, 50.0), omega)
        assert area == pytest.approx(1.7**2, rel=1e-4)


# --- the sequence: spectra, variances -------------------------------------------------


def test_spectra_match_dryden_in_octave_bands(moderate_low):
    su, sv, sw, lu, lv, lw = dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)
    models = ((phi_u, su, lu), (phi_vw, sv, lv), (phi_vw, sw, lw))
    for k, (phi, sigma, scale) in enumerate(models):
        omega, psd = welch(moderate_low[:, k], DT_S, WELCH_SEGMENT)
        ratios = band_ratios(psd, phi(omega, sigma, scale, AIRSPEED_MPS), omega)
        assert max(abs(r - 1.0) for r in ratios) < BAND_TOLERANCE, (k, ratios)


def test_spectrum_test_would_see_a_wrong_scale_length(moderate_low):
    # the check above discriminates: the w series against L_u instead of L_w fails it
    _, _, sw, lu, _, _ = dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)
    omega, psd = welch(moderate_low[:, 2], DT_S, WELCH_SEGMENT)
    ratios = band_ratios(psd, phi_vw(omega, sw, lu, AIRSPEED_MPS), omega)
    assert max(abs(r - 1.0) for r in ratios) > 2.0 * BAND_TOLERANCE


def test_sample_sigmas(moderate_low):
    sigmas = np.array(dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)[:3])
    np.testing.assert_allclose(moderate_low.std(axis=0), sigmas, rtol=SIGMA_TOLERANCE)
    assert abs(moderate_low.mean(axis=0)).max() < 0.05 * sigmas.min()


def test_intensities_scale_15_30_45_at_low_altitude():
    light, moderate, severe = (
        DrydenTurbulence(name, seed=3, dt_s=DT_S).sample(2000, H_LOW_M, AIRSPEED_MPS)
        for name in ("light", "moderate", "severe")
    )
    np.testing.assert_allclose(moderate, 2.0 * light, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(severe, 3.0 * light, rtol=1e-12, atol=1e-15)
    assert light.std() > 0.0


def test_variance_independent_of_step():
    sigmas = np.array(dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)[:3])
    fine = DrydenTurbulence("moderate", 11, 0.004).sample(2**20, H_LOW_M, AIRSPEED_MPS)
    coarse = DrydenTurbulence("moderate", 12, 0.02).sample(2**18, H_LOW_M, AIRSPEED_MPS)
    np.testing.assert_allclose(fine.std(axis=0), sigmas, rtol=SIGMA_TOLERANCE)
    np.testing.assert_allclose(coarse.std(axis=0), sigmas, rtol=SIGMA_TOLERANCE)
    np.testing.assert_allclose(fine.std(axis=0), coarse.std(axis=0), rtol=SIGMA_TOLERANCE)


def test_exact_at_a_coarse_step():
    # dt = 1 s against T_u = 5.76 s, T_w = 3.05 s: the sample autocorrelation is the
    # continuous one, exp(-tau/T) (u) and (1 - tau/(2T)) exp(-tau/T) (v, w), and the
    # variance is sigma^2; an Euler step would be off by tens of per cent here.
    dt = 1.0
    su, sv, sw, lu, lv, lw = dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)
    x = DrydenTurbulence("moderate", 5, dt).sample(2**18, H_LOW_M, AIRSPEED_MPS)
    np.testing.assert_allclose(x.std(axis=0), (su, sv, sw), rtol=0.03)
    for k, (scale, lateral) in enumerate(((lu, False), (lv, True), (lw, True))):
        c = x[:, k] / x[:, k].std()
        t = scale / AIRSPEED_MPS
        for lag in (1, 2, 4):
            tau = lag * dt
            expected = (1.0 - tau / (2.0 * t) if lateral else 1.0) * math.exp(-tau / t)
            assert float(np.mean(c[lag:] * c[:-lag])) == pytest.approx(expected, abs=0.02)


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (independent of sitl)."""
    squarings = max(0, math.ceil(math.log2(max(np.abs(m).sum(axis=0).max(), 1e-300)))) + 4
    x = m / 2.0**squarings
    result = term = np.eye(len(m))
    for k in range(1, 30):
        term = term @ x / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


@pytest.mark.parametrize("eps", [1e-4, 0.01, 0.3, 1.0, 5.0])
def test_filter_steps_are_the_exact_solution(eps):
    # T = 1, dt = eps. Second order: A = [[-1, 0], [1, -1]], B = [sqrt(2), 0]; the
    # transition exp(A dt) and the noise covariance by Van Loan's method,
    # Q = F22^T F12 with F = exp([[-A, B B^T], [0, A^T]] dt).
    a = np.array([[-1.0, 0.0], [1.0, -1.0]])
    bbt = np.array([[2.0, 0.0], [0.0, 0.0]])
    f = expm(np.block([[-a, bbt], [np.zeros((2, 2)), a.T]]) * eps)
    q_ref = f[2:, 2:].T @ f[:2, 2:]
    phi_ref = expm(a * eps)

    def advanced(x0: tuple[float, float], n: tuple[float, float]) -> np.ndarray:
        x = np.array(x0)
        turbulence._advance_second_order(x, 0, eps, *n)
        return x

    phi = np.column_stack([advanced((1.0, 0.0), (0.0, 0.0)), advanced((0.0, 1.0), (0.0, 0.0))])
    chol = np.column_stack([advanced((0.0, 0.0), (1.0, 0.0)), advanced((0.0, 0.0), (0.0, 1.0))])
    np.testing.assert_allclose(phi, phi_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(chol @ chol.T, q_ref, rtol=1e-9, atol=1e-300)
    # stationary: P = Phi P Phi^T + Q with P = [[1, 1/2], [1/2, 1/2]], output variance 1
    p = np.array([[1.0, 0.5], [0.5, 0.5]])
    np.testing.assert_allclose(phi @ p @ phi.T + chol @ chol.T, p, rtol=1e-12, atol=1e-15)
    c = np.array([math.sqrt(3.0), 1.0 - math.sqrt(3.0)]) / math.sqrt(2.0)
    assert c @ p @ c == pytest.approx(1.0, rel=1e-14)
    # first order: x' = -x + sqrt(2) xi
    x = np.array([1.0])
    turbulence._advance_first_order(x, 0, eps, 0.0)
    assert x[0] == pytest.approx(math.exp(-eps), rel=1e-14)
    x = np.array([0.0])
    turbulence._advance_first_order(x, 0, eps, 1.0)
    assert x[0] ** 2 == pytest.approx(-math.expm1(-2.0 * eps), rel=1e-12)


def test_unit_variance_kept_when_height_and_airspeed_change():
    # the normalised filter state has the same stationary covariance for every T
    gen = DrydenTurbulence("severe", 21, 0.1)
    heights = (30.0, 150.0, 280.0)
    samples = []
    for i in range(200_000):
        h = heights[(i // 500) % 3]
        u, v, w = gen.step(h, 25.0 + 10.0 * ((i // 700) % 4))
        su, sv, sw, _, _, _ = dryden_parameters(h, TURBULENCE_SEVERE)
        samples.append((u / su, v / sv, w / sw))
    np.testing.assert_allclose(np.std(samples, axis=0), 1.0, rtol=SIGMA_TOLERANCE)


# --- determinism and the interfaces ------------------------------------------------------


def test_same_seed_same_sequence_bit_for_bit():
    a = DrydenTurbulence("moderate", 42, DT_S).sample(10_000, H_LOW_M, AIRSPEED_MPS)
    b = DrydenTurbulence("moderate", 42, DT_S).sample(10_000, H_LOW_M, AIRSPEED_MPS)
    c = DrydenTurbulence("moderate", 43, DT_S).sample(10_000, H_LOW_M, AIRSPEED_MPS)
    assert a.tobytes() == b.tobytes()
    assert np.all(a != c)


def test_step_and_sample_agree_across_a_noise_chunk():
    n = turbulence.NOISE_CHUNK_STEPS + 300
    by_step = DrydenTurbulence("light", 7, DT_S)
    stepped = np.array([by_step.step(H_LOW_M, AIRSPEED_MPS) for _ in range(n)])
    sampled = DrydenTurbulence("light", 7, DT_S).sample(n, H_LOW_M, AIRSPEED_MPS)
    assert stepped.tobytes() == sampled.tobytes()
    assert by_step.current(H_LOW_M) == tuple(stepped[-1])


def test_starts_stationary():
    # the first samples already have the stationary spread (no start-up transient)
    first = np.array([DrydenTurbulence("moderate", s, DT_S).current(H_LOW_M) for s in range(4000)])
    sigmas = np.array(dryden_parameters(H_LOW_M, TURBULENCE_MODERATE)[:3])
    np.testing.assert_allclose(first.std(axis=0), sigmas, rtol=SIGMA_TOLERANCE)


def test_refuses_bad_arguments():
    with pytest.raises(ValueError, match="intensity"):
        DrydenTurbulence("extreme", 0, DT_S)
    with pytest.raises(ValueError, match="seed"):
        DrydenTurbulence("light", -1, DT_S)
    with pytest.raises(ValueError, match="seed"):
        DrydenTurbulence("light", 1.5, DT_S)  # type: ignore[arg-type]
    for dt in (0.0, -0.01, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt_s"):
            DrydenTurbulence("light", 0, dt)


def test_gust_frame_to_ned():
    # u along the track, v to its right, w down; track clockwise from north
    np.testing.assert_allclose(gust_to_ned(1.0, 2.0, 3.0, 0.0), (1.0, 2.0, 3.0), atol=1e-15)
    np.testing.assert_allclose(gust_to_ned(1.0, 0.0, 0.0, math.pi / 2), (0, 1, 0), atol=1e-15)
    np.testing.assert_allclose(gust_to_ned(0.0, 1.0, 0.0, math.pi / 2), (-1, 0, 0), atol=1e-15)
    np.testing.assert_allclose(gust_to_ned(1.0, 1.0, 0.0, math.pi), (-1, -1, 0), atol=1e-15)


def test_incomplete_gamma_series_and_closed_form_meet():
    lower = turbulence._lower_gamma_regularized
    edge = turbulence._GAMMA_SERIES_BELOW
    for n in (1, 2, 3):
        below, above = lower(n, edge * (1 - 1e-12)), lower(n, edge)
        assert below == pytest.approx(above, rel=1e-10)
    x = 1e-6
    assert lower(2, x) == pytest.approx(x**2 / 2 * (1 - 2 * x / 3), rel=1e-12)
    assert lower(3, x) == pytest.approx(x**3 / 6 * (1 - 3 * x / 4), rel=1e-12)
    assert lower(3, 0.0) == 0.0


PROGRAM = """
import json
from sitl.environment.turbulence import DrydenTurbulence
gen = DrydenTurbulence("severe", 99, 0.004)
print(json.dumps([gen.step(60.0 + 0.1 * k, 30.0) for k in range(300)]))
"""


@pytest.mark.build
def test_compiled_and_interpreted_agree():
    def start(disable_jit: bool) -> subprocess.Popen[str]:
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
        return subprocess.Popen(
            [sys.executable, "-c", PROGRAM], env=env, stdout=subprocess.PIPE, text=True
        )

    runs = [start(False), start(True)]  # side by side
    outputs = [run.communicate(timeout=60)[0] for run in runs]
    assert [run.returncode for run in runs] == [0, 0]
    compiled, interpreted = (np.array(json.loads(out)) for out in outputs)
    np.testing.assert_allclose(compiled, interpreted, rtol=1e-12, atol=1e-14)
