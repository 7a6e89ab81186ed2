"""The aerodynamic model term by term: the book's matrices and each switchable term."""

import math

import numpy as np
import pytest

from sitl.model import aerodynamics
from sitl.model.layout import (
    A_CD0,
    A_CD_ALPHA,
    A_CD_ELEVATOR,
    A_CL0,
    A_CL_ALPHA,
    A_CM_ALPHA,
    A_CM_ELEVATOR,
    A_CN_BETA,
    A_CN_RUDDER,
    A_CROLL_AILERON,
    A_CROLL_BETA,
    A_CROLL_PHI,
    A_CROLL_RUDDER,
    A_CY_BETA,
    A_CY_RUDDER,
)
from sitl.profile.aircraft import ModelOptions, load_aircraft

BOOK = load_aircraft("book-c172")
RHO, V = 1.225, 44.0
QS = 0.5 * RHO * V * V * BOOK.geometry.wing_area
SPAN, CHORD = BOOK.geometry.span, BOOK.geometry.mean_chord


def forces(options=None, *, alpha=0.0, beta=0.0, p=0.0, q=0.0, r=0.0, phi=0.0, da=0.0, de=0.0,
           dr=0.0):  # fmt: skip
    a = BOOK.pack(options or ModelOptions())
    return np.array(
        aerodynamics.forces_moments(a, RHO, V, alpha, beta, p, q, r, phi, da, de, dr, V, 0.0)
    ), a


def test_longitudinal_matrix_and_the_high_alpha_rotation():
    alpha, de = 0.1, 0.05
    f, a = forces(alpha=alpha, de=de)
    cd = a[A_CD0] + a[A_CD_ALPHA] * alpha + a[A_CD_ELEVATOR] * de
    cl = a[A_CL0] + a[A_CL_ALPHA] * alpha
    cm = a[A_CM_ALPHA] * alpha + a[A_CM_ELEVATOR] * de
    assert f[0] == pytest.approx(-cd * QS * math.cos(alpha) + cl * QS * math.sin(alpha))
    assert f[2] == pytest.approx(-cd * QS * math.sin(alpha) - cl * QS * math.cos(alpha))
    assert f[4] == pytest.approx(cm * QS * CHORD)
    small, _ = forces(ModelOptions(high_alpha=False), alpha=alpha, de=de)
    assert small[0] == pytest.approx(-cd * QS)  # the small-angle form
    assert small[2] == pytest.approx(-cl * QS)
    at_zero, _ = forces(alpha=0.0)
    at_zero_small, _ = forces(ModelOptions(high_alpha=False), alpha=0.0)
    np.testing.assert_allclose(at_zero, at_zero_small)  # the two agree at alpha = 0


def test_lateral_matrix():
    beta, da, dr = 0.05, 0.1, -0.2
    f, a = forces(beta=beta, da=da, dr=dr)
    assert f[1] == pytest.approx((a[A_CY_BETA] * beta + a[A_CY_RUDDER] * dr) * QS)
    roll = a[A_CROLL_BETA] * beta + a[A_CROLL_AILERON] * da + a[A_CROLL_RUDDER] * dr
    assert f[3] == pytest.approx(roll * QS * SPAN)
    assert f[5] == pytest.approx((a[A_CN_BETA] * beta + a[A_CN_RUDDER] * dr) * QS * SPAN)


def test_dihedral_roll_feedback_is_switchable():
    phi = math.radians(10.0)
    on, a = forces(phi=phi)
    off, _ = forces(ModelOptions(dihedral=False), phi=phi)
    assert on[3] == pytest.approx(a[A_CROLL_PHI] * phi * QS * SPAN)
    assert on[3] < 0.0  # rolled right: the feedback rolls it back left
    assert off[3] == 0.0


def test_rate_derivatives_are_switched_with_the_damping():
    c172 = load_aircraft("c172")
    args = (1.1, 44.0, 0.05, 0.0, 0.2, 0.1, 0.1, 0.0, 0.0, 0.0, 0.0, 44.0, 0.0)
    on = np.array(aerodynamics.forces_moments(c172.pack(), *args))
    off = np.array(aerodynamics.forces_moments(c172.pack(ModelOptions(damping=False)), *args))
    qs = 0.5 * 1.1 * 44.0**2 * c172.geometry.wing_area
    b, c = c172.geometry.span, c172.geometry.mean_chord
    p_hat, q_hat, r_hat = 0.2 * b / 88.0, 0.1 * c / 88.0, 0.1 * b / 88.0
    ad, ref = c172.aerodynamics, c172.geometry
    rate_alpha = min(0.05, ad.rate_alpha_max)  # alpha 0.05 rad, inside the tables
    roll_r = ad.roll_r + ad.roll_r_alpha * rate_alpha
    side = ((ad.side_p + ad.side_p_alpha * rate_alpha) * p_hat
            + (ad.side_r + ad.side_r_alpha * rate_alpha) * r_hat) * qs  # fmt: skip
    assert on[1] - off[1] == pytest.approx(side)
    # the moments about the CG: the coefficients' about the reference point, and the arm
    expected_roll = (ad.roll_p * p_hat + roll_r * r_hat) * qs * b - ref.aero_reference_z * side
    assert on[3] - off[3] == pytest.approx(expected_roll)
    arm = ref.aero_reference_z * (on[0] - off[0]) - ref.aero_reference_x * (on[2] - off[2])
    assert on[4] - off[4] == pytest.approx(ad.pitch_q * q_hat * qs * c + arm)
    expected_yaw = (ad.yaw_p * p_hat + ad.yaw_r * r_hat) * qs * b + ref.aero_reference_x * side
    assert on[5] - off[5] == pytest.approx(expected_yaw)
    assert on[3] < off[3]  # a roll rate is opposed


def test_flow_angles():
    airspeed, alpha, beta = aerodynamics.flow_angles(40.0, 3.0, 4.0)
    assert airspeed == pytest.approx(math.sqrt(1600 + 9 + 16))
    assert alpha == pytest.approx(math.atan2(4.0, 40.0))
    assert beta == pytest.approx(math.asin(3.0 / airspeed))
    assert aerodynamics.flow_angles(0.0, 0.0, 0.0) == (0.0, 0.0, 0.0)


def test_stall_model_off_in_the_book_and_on_in_the_c172():
    book, c172 = BOOK.pack(), load_aircraft("c172").pack()
    # the book's lift is linear at every angle
    assert aerodynamics.lift_coefficient(book, 0.5, 0.0, 0.0) == pytest.approx(0.5674 + 0.005)
    lift = [aerodynamics.lift_coefficient(c172, math.radians(d), 0.0, 0.0) for d in range(30)]
    peak = int(np.argmax(lift))
    assert 12 <= peak <= 16
    assert 1.3 < lift[peak] < 1.6
    assert lift[25] < 0.5 * lift[peak]  # the lift breaks past the stall


def test_alpha_rate_terms_solve_their_own_lift_loop():
    c172 = load_aircraft("c172")
    a = c172.pack()
    rho, speed, alpha = 1.1, 50.0, 0.05
    u_air, w_air = speed * math.cos(alpha), speed * math.sin(alpha)
    u_dot, w_dot = -0.3, 4.0  # the accelerations every other load gives [m/s^2]
    fx, fz, moment = aerodynamics.alpha_rate_loads(a, rho, speed, alpha, u_air, w_air, u_dot, w_dot)
    # the alpha rate the loads add up to, their own lift included, is the one they used
    mass = c172.mass.mass
    w_total, u_total = w_dot + fz / mass, u_dot + fx / mass
    alpha_dot = (u_air * w_total - w_air * u_total) / speed**2
    qbar_s = 0.5 * rho * speed**2 * c172.geometry.wing_area
    scale = c172.geometry.mean_chord / (2.0 * speed)
    lift = qbar_s * c172.aerodynamics.lift_alpha_dot * scale * alpha_dot
    assert math.hypot(fx, fz) == pytest.approx(abs(lift), rel=1e-12)
    assert fz < 0.0  # alpha rising: lift up
    pitch = qbar_s * c172.geometry.mean_chord * c172.aerodynamics.pitch_alpha_dot * scale
    arm = c172.geometry.aero_reference_z * fx - c172.geometry.aero_reference_x * fz
    assert moment == pytest.approx(pitch * alpha_dot + arm, rel=1e-12)
    assert moment < 0.0  # C_malpha' damps the rise
    # the book has none: no alpha-dot terms, nothing added
    assert not aerodynamics.has_alpha_rate_terms(BOOK.pack())
