"""Frame conversions: the book's DCM, the quaternion, Euler angles and their rates."""

import math

import numpy as np
import pytest

from sitl import frames

N_SAMPLES = 300
HALF_PI = 0.5 * math.pi


def _dcm_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    return np.array(frames.dcm_body_to_ned(phi, theta, psi)).reshape(3, 3)


def _dcm_quaternion(q: tuple[float, float, float, float] | np.ndarray) -> np.ndarray:
    return np.array(frames.quaternion_to_dcm(*(float(c) for c in q))).reshape(3, 3)


def _wrapped(angle: float | np.ndarray) -> float | np.ndarray:
    """An angle difference wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _random_euler(rng: np.random.Generator, n: int, theta_max: float) -> np.ndarray:
    """n attitudes (phi, theta, psi): phi and psi in (-pi, pi], |theta| <= theta_max."""
    phi = -rng.uniform(-math.pi, math.pi, n)  # (-pi, pi]
    theta = rng.uniform(-theta_max, theta_max, n)
    psi = -rng.uniform(-math.pi, math.pi, n)
    return np.column_stack((phi, theta, psi))


def _random_unit_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _advance_quaternion(q: np.ndarray, rates: tuple[float, float, float], h: float) -> np.ndarray:
    """One RK4 step of the quaternion kinematics under constant body rates (h may be < 0)."""

    def f(y: np.ndarray) -> np.ndarray:
        return np.array(frames.quaternion_rates(*(float(c) for c in y), *rates))

    k1 = f(q)
    k2 = f(q + 0.5 * h * k1)
    k3 = f(q + 0.5 * h * k2)
    k4 = f(q + h * k3)
    return q + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# --- the direction cosine matrix --------------------------------------------------


def test_euler_dcm_is_a_proper_rotation_for_random_attitudes() -> None:
    rng = np.random.default_rng(20160101)
    for phi, theta, psi in _random_euler(rng, N_SAMPLES, HALF_PI):
        c = _dcm_euler(phi, theta, psi)
        np.testing.assert_allclose(c @ c.T, np.eye(3), rtol=0.0, atol=1e-14)
        assert np.linalg.det(c) == pytest.approx(1.0, abs=1e-14)


def test_quaternion_dcm_is_a_proper_rotation_for_random_quaternions() -> None:
    rng = np.random.default_rng(172)
    for q in _random_unit_quaternions(rng, N_SAMPLES):
        c = _dcm_quaternion(q)
        np.testing.assert_allclose(c @ c.T, np.eye(3), rtol=0.0, atol=1e-14)
        assert np.linalg.det(c) == pytest.approx(1.0, abs=1e-14)


def test_euler_and_quaternion_dcms_agree_for_the_same_attitude() -> None:
    rng = np.random.default_rng(44)
    for phi, theta, psi in _random_euler(rng, N_SAMPLES, HALF_PI):
        q = frames.euler_to_quaternion(phi, theta, psi)
        assert math.fsum(c * c for c in q) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(
            _dcm_quaternion(q), _dcm_euler(phi, theta, psi), rtol=0.0, atol=1e-14
        )


@pytest.mark.parametrize(
    ("euler_deg", "body", "ned"),
    [
        # heading east: the nose points east
        ((0.0, 0.0, 90.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        # heading south-west: the right wing points north-west
        ((0.0, 0.0, -135.0), (0.0, 1.0, 0.0), (math.sqrt(0.5), -math.sqrt(0.5), 0.0)),
        # nose up 30 deg: the nose points north and up (negative down)
        ((0.0, 30.0, 0.0), (1.0, 0.0, 0.0), (math.sqrt(0.75), 0.0, -0.5)),
        # right wing down 30 deg: the right wing points east and down
        ((30.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, math.sqrt(0.75), 0.5)),
        # pitch 90 deg: the belly points north
        ((0.0, 90.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
    ],
)
def test_dcm_maps_body_axes_onto_the_book_directions(
    euler_deg: tuple[float, float, float],
    body: tuple[float, float, float],
    ned: tuple[float, float, float],
) -> None:
    phi, theta, psi = (math.radians(a) for a in euler_deg)
    q = frames.euler_to_quaternion(phi, theta, psi)
    for c in (_dcm_euler(phi, theta, psi), _dcm_quaternion(q)):
        np.testing.assert_allclose(c @ np.array(body), ned, rtol=0.0, atol=1e-15)


# --- Euler angles <-> quaternion ---------------------------------------------------


def test_euler_quaternion_euler_round_trip() -> None:
    rng = np.random.default_rng(6360)
    for euler in _random_euler(rng, N_SAMPLES, math.radians(89.9)):
        back = np.array(frames.quaternion_to_euler(*frames.euler_to_quaternion(*euler)))
        np.testing.assert_allclose(_wrapped(back - euler), 0.0, rtol=0.0, atol=1e-11)
        assert -math.pi <= back[0] <= math.pi
        assert -HALF_PI <= back[1] <= HALF_PI
        assert -math.pi <= back[2] <= math.pi


def test_quaternion_euler_quaternion_round_trip_up_to_sign() -> None:
    rng = np.random.default_rng(1111)
    for q in _random_unit_quaternions(rng, N_SAMPLES):
        back = np.array(frames.euler_to_quaternion(*frames.quaternion_to_euler(*q)))
        error = min(np.abs(back - q).max(), np.abs(back + q).max())
        assert error < 1e-11


def test_euler_angles_of_a_quaternion_reproduce_its_dcm_away_from_the_vertical() -> None:
    rng = np.random.default_rng(16)
    for q in _random_unit_quaternions(rng, N_SAMPLES):
        euler = frames.quaternion_to_euler(*q)
        np.testing.assert_allclose(_dcm_euler(*euler), _dcm_quaternion(q), rtol=0.0, atol=1e-11)


# --- the vertical: theta = +-90 deg --------------------------------------------------

# (theta, phi, psi): at theta = +90 deg only phi - psi is defined, at -90 deg phi + psi
_VERTICAL_CASES = [
    (sign * HALF_PI, phi, psi)
    for sign in (1.0, -1.0)
    for phi, psi in ((0.3, 0.5), (1.0, -2.0), (-0.4, 0.9), (2.5, 0.0), (0.0, -1.5), (0.0, 0.0))
]


@pytest.mark.parametrize(("theta", "phi", "psi"), _VERTICAL_CASES)
def test_quaternion_is_well_defined_at_the_vertical(theta: float, phi: float, psi: float) -> None:
    q = frames.euler_to_quaternion(phi, theta, psi)
    assert all(math.isfinite(c) for c in q)
    assert math.fsum(c * c for c in q) == pytest.approx(1.0, abs=1e-15)
    c = _dcm_quaternion(q)
    np.testing.assert_allclose(c, _dcm_euler(phi, theta, psi), rtol=0.0, atol=1e-15)
    # the nose points straight up (theta = +90) or straight down (theta = -90)
    np.testing.assert_allclose(c[:, 0], (0.0, 0.0, -math.copysign(1.0, theta)), atol=1e-15)

    phi_out, theta_out, psi_out = frames.quaternion_to_euler(*q)
    assert math.isfinite(phi_out)
    assert math.isfinite(psi_out)
    assert theta_out == pytest.approx(theta, abs=1e-12)
    assert abs(theta_out) <= HALF_PI


def test_euler_angles_at_the_vertical_reproduce_the_quaternion_dcm() -> None:
    for theta, phi, psi in _VERTICAL_CASES:
        q = frames.euler_to_quaternion(phi, theta, psi)
        euler = frames.quaternion_to_euler(*q)
        np.testing.assert_allclose(_dcm_euler(*euler), _dcm_quaternion(q), rtol=0.0, atol=1e-7)


def test_quaternion_integrates_through_the_vertical_in_a_loop() -> None:
    """A steady pitch rate loops through theta = +-90 deg: q passes it like any attitude."""
    pitch_rate = 0.5  # [rad/s]
    dt = 0.004
    n = round(2.0 * math.pi / pitch_rate / dt)
    q = np.array(frames.euler_to_quaternion(0.0, 0.0, -0.7))  # wings level: over the top
    q_start = q.copy()
    theta_max = theta_min = 0.0
    for _ in range(n):
        q = _advance_quaternion(q, (0.0, pitch_rate, 0.0), dt)
        q /= np.linalg.norm(q)  # as sitl.sim.simulation.advance does after every step
        phi, theta, psi = frames.quaternion_to_euler(*q)
        theta_max, theta_min = max(theta_max, theta), min(theta_min, theta)
        np.testing.assert_allclose(
            _dcm_euler(phi, theta, psi), _dcm_quaternion(q), rtol=0.0, atol=1e-10
        )
    # it went over the top and under the bottom: within one step of the vertical
    assert theta_max > HALF_PI - pitch_rate * dt
    assert theta_min < -HALF_PI + pitch_rate * dt
    # the end is the analytic body rotation q_start (x) exp(Q t / 2 about y), Q t ~ 2 pi
    t_end = n * dt
    angle = pitch_rate * t_end
    rotation = np.array([math.cos(0.5 * angle), 0.0, math.sin(0.5 * angle), 0.0])
    w0, x0, y0, z0 = q_start
    w1, x1, y1, z1 = rotation
    expected = np.array(
        [
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
        ]
    )
    np.testing.assert_allclose(q, expected, rtol=0.0, atol=1e-10)


# --- Rotating vectors -----------------------------------------------------------------


def test_body_to_ned_is_the_dcm_times_the_vector_and_ned_to_body_its_transpose() -> None:
    rng = np.random.default_rng(4)
    for _ in range(N_SAMPLES):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        c = frames.quaternion_to_dcm(*(float(v) for v in q))
        v = rng.normal(scale=30.0, size=3)
        x, y, z = (float(k) for k in v)
        ned = np.array(frames.body_to_ned(c, x, y, z))
        np.testing.assert_allclose(ned, _dcm_quaternion(q) @ v, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(
            frames.ned_to_body(c, x, y, z), _dcm_quaternion(q).T @ v, rtol=0.0, atol=1e-12
        )
        back = frames.ned_to_body(c, *(float(k) for k in ned))
        np.testing.assert_allclose(back, v, rtol=0.0, atol=1e-12)


def test_body_to_ned_sums_each_row_left_to_right() -> None:
    """(c11 x + c12 y) + c13 z: the grouping every caller's bits depend on."""
    c = frames.dcm_body_to_ned(0.3, -0.2, 1.1)
    x, y, z = 0.1, 1e16, -1e16
    assert frames.body_to_ned(c, x, y, z)[0] == (c[0] * x + c[1] * y) + c[2] * z
    assert frames.ned_to_body(c, x, y, z)[0] == (c[0] * x + c[3] * y) + c[6] * z


# --- Euler-angle kinematics -----------------------------------------------------------


def _book_euler_rates(
    phi: float, theta: float, p: float, q: float, r: float
) -> tuple[float, float, float]:
    """The book's Euler-angle kinematics: (phi', theta', psi') [rad/s] from body rates.

    Singular at theta = +-90 deg, which is why the simulator integrates the quaternion;
    here it is the independent reference for that integration.
    """
    sphi, cphi = math.sin(phi), math.cos(phi)
    phi_dot = p + (q * sphi + r * cphi) * math.tan(theta)
    theta_dot = q * cphi - r * sphi
    psi_dot = (q * sphi + r * cphi) / math.cos(theta)
    return phi_dot, theta_dot, psi_dot


@pytest.mark.parametrize(
    "euler",
    [(0.0, 0.0, 0.0), (0.3, 0.4, 1.0), (-1.2, -0.7, -2.5), (2.5, 1.2, 0.1), (-2.9, -1.45, 2.9)],
)
@pytest.mark.parametrize("rates", [(0.2, -0.3, 0.5), (1.0, 0.5, -0.8), (0.0, 0.0, 0.7)])
def test_euler_rates_are_the_derivative_of_the_integrated_attitude(
    euler: tuple[float, float, float], rates: tuple[float, float, float]
) -> None:
    q = np.array(frames.euler_to_quaternion(*euler))
    h = 1e-4  # [s]: central difference error ~h^2 (1e-8), rounding ~1e-16 / h
    ahead = np.array(frames.quaternion_to_euler(*_advance_quaternion(q, rates, h)))
    behind = np.array(frames.quaternion_to_euler(*_advance_quaternion(q, rates, -h)))
    numeric = _wrapped(ahead - behind) / (2.0 * h)
    analytic = np.array(_book_euler_rates(euler[0], euler[1], *rates))
    # the truncation error h^2 f''' / 6 grows as 1/cos(theta)^3 (measured: 1.4e-9 at
    # theta = 0, 1.2e-6 at theta = -83 deg; a wrong term would be off by ~0.1 rad/s)
    scale = 1.0 / math.cos(euler[1])
    np.testing.assert_allclose(numeric, analytic, rtol=0.0, atol=2e-8 * scale**3)


def test_euler_rates_of_a_pure_pitch_rate_in_a_bank() -> None:
    """In a 60 deg bank a body pitch rate splits into pitch (cos phi) and yaw (sin phi)."""
    phi = math.radians(60.0)
    phi_dot, theta_dot, psi_dot = _book_euler_rates(phi, 0.0, 0.0, 0.1, 0.0)
    assert phi_dot == pytest.approx(0.0, abs=1e-16)
    assert theta_dot == pytest.approx(0.05, rel=1e-14)
    assert psi_dot == pytest.approx(0.1 * math.sqrt(0.75), rel=1e-14)


def test_quaternion_rates_carry_a_norm_correction_only_off_the_unit_sphere() -> None:
    q = np.array(frames.euler_to_quaternion(0.3, -0.2, 1.1))
    rates = (0.4, -0.1, 0.25)
    dq = np.array(frames.quaternion_rates(*q, *rates))
    assert float(q @ dq) == pytest.approx(0.0, abs=1e-16)  # tangent to |q| = 1
    scaled = 1.01 * q  # |q|^2 = 1.0201: the correction pulls it back inward
    dq_scaled = np.array(frames.quaternion_rates(*scaled, *rates))
    assert float(scaled @ dq_scaled) < 0.0
    gain = frames.QUATERNION_NORM_GAIN_PER_S
    assert float(scaled @ dq_scaled) == pytest.approx(gain * (1.0 - 1.0201) * 1.0201, rel=1e-12)


def test_wrap_pi() -> None:
    angles = np.array([0.0, 1.0, math.pi, -math.pi, 3.5, -3.5, 7.0, -20.0])
    for a in angles:
        w = frames.wrap_pi(float(a))
        assert -math.pi <= w < math.pi
        assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-14)
        assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-14)


def test_euler_rates_are_the_derivative_of_the_angles_the_quaternion_flies():
    phi, theta, psi = math.radians(25.0), math.radians(-8.0), math.radians(120.0)
    p, q, r = 0.3, -0.1, 0.2
    quat = frames.euler_to_quaternion(phi, theta, psi)
    dt = 1e-6
    dq = frames.quaternion_rates(*quat, p, q, r)
    later = [a + dt * b for a, b in zip(quat, dq, strict=True)]
    norm = math.sqrt(sum(x * x for x in later))
    after = frames.quaternion_to_euler(*(x / norm for x in later))
    expected = [(b - a) / dt for a, b in zip((phi, theta, psi), after, strict=True)]
    assert frames.euler_rates(phi, theta, p, q, r) == pytest.approx(expected, rel=1e-4)
