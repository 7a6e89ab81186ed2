"""Aerodynamic forces and moments: the book's coefficient matrices, and more.

The book (Motes) writes the coefficients as two linear matrix products:
    [C_D C_L C_m] = [C_D0 C_L0 C_m0] + [[C_Da C_DiH C_Dde], ...] [alpha iH de]
    [C_Y C_l C_n] = [[C_Yb C_YdA C_YdR], ...] [beta dA dR] + C_ldi phi  (roll only)
Beyond the book, for realistic profiles (all zero in book-c172): induced drag
k C_L^2; drag of the elevator's and the sideslip's magnitude; a stall (Beard &
McLain, *Small Unmanned Aircraft*, 2012, eqs. 4.9-4.10: a sigmoid blend to
flat-plate lift past the stall angle); the usual non-dimensional rate derivatives
(C_Lq, C_mq, C_lp, C_lr, C_np, C_nr, C_Yp, C_Yr; C_lr, C_Yp and C_Yr linear in
alpha over [0, rate_alpha_max], as JSBSim's c172p tables them); the elevator's and
rudder's moments in the propeller's slipstream (JSBSim c172p's
``aero/function/qbar-induced-psf``: the far wake's velocity u + 2 v_i, v_i the
induced velocity at the disc); the moments taken about an aerodynamic reference
point away from the CG (the forces' moment arm added); and the lift and pitching
moment of the rate of change of alpha (C_Lalpha', C_malpha': ``alpha_rate_loads``,
added once the other loads give alpha'). Drag, side force and lift are wind-axis
forces, rotated to the body by alpha (the book's high-alpha option) and, with
``wind_axes``, by beta as well, as JSBSim does.
Forces come out in body FRD [N], moments about the CG in body axes [N m].
"""

import math

import numpy as np

from sitl.compile.jit import kernel
from sitl.limits import clip
from sitl.model.layout import (
    A_AERO_REF_X,
    A_AERO_REF_Z,
    A_CD0,
    A_CD_ALPHA,
    A_CD_BETA_MAGNITUDE,
    A_CD_ELEVATOR,
    A_CD_ELEVATOR_MAGNITUDE,
    A_CD_IH,
    A_CD_INDUCED,
    A_CHORD,
    A_CL0,
    A_CL_ALPHA,
    A_CL_ALPHA_DOT,
    A_CL_ELEVATOR,
    A_CL_IH,
    A_CL_Q,
    A_CM0,
    A_CM_ALPHA,
    A_CM_ALPHA_DOT,
    A_CM_ELEVATOR,
    A_CM_IH,
    A_CM_Q,
    A_CN_AILERON,
    A_CN_BETA,
    A_CN_P,
    A_CN_R,
    A_CN_RUDDER,
    A_CROLL_AILERON,
    A_CROLL_BETA,
    A_CROLL_P,
    A_CROLL_PHI,
    A_CROLL_R,
    A_CROLL_R_ALPHA,
    A_CROLL_RUDDER,
    A_CY_AILERON,
    A_CY_BETA,
    A_CY_P,
    A_CY_P_ALPHA,
    A_CY_R,
    A_CY_R_ALPHA,
    A_CY_RUDDER,
    A_INCIDENCE,
    A_MASS,
    A_OPT_DAMPING,
    A_OPT_DIHEDRAL,
    A_OPT_HIGH_ALPHA,
    A_RATE_ALPHA_MAX,
    A_SPAN,
    A_STALL_ALPHA,
    A_STALL_SHARPNESS,
    A_TAIL_SLIPSTREAM,
    A_WIND_AXES,
    A_WING_AREA,
)

# Below this airspeed [m/s] the flow angles are undefined; they are taken as zero
# and the dynamic pressure (rho V^2 / 2, a few mPa here) carries no force.
MIN_AIRSPEED_FOR_ANGLES_MPS = 0.1


@kernel
def flow_angles(u_air: float, v_air: float, w_air: float) -> tuple[float, float, float]:
    """(airspeed [m/s], alpha [rad], beta [rad]) of the body-frame air-relative velocity.

    alpha = atan2(W, U) and beta = asin(V / |v|), the book's definitions.
    """
    airspeed = math.hypot(math.hypot(u_air, v_air), w_air)  # no overflow before 1e308
    if airspeed < MIN_AIRSPEED_FOR_ANGLES_MPS:
        return airspeed, 0.0, 0.0
    return airspeed, math.atan2(w_air, u_air), math.asin(max(-1.0, min(1.0, v_air / airspeed)))


@kernel
def lift_coefficient(a: np.ndarray, alpha: float, elevator_rad: float, q_hat: float) -> float:
    """C_L [-]: the book's linear lift, blended into flat-plate lift past the stall."""
    linear = (
        a[A_CL0]
        + a[A_CL_ALPHA] * alpha
        + a[A_CL_IH] * a[A_INCIDENCE]
        + a[A_CL_ELEVATOR] * elevator_rad
    )
    stall = a[A_STALL_ALPHA]
    if stall > 0.0:
        m = a[A_STALL_SHARPNESS]
        # exponents clipped so that the blend stays finite at any alpha
        e_minus = math.exp(min(-m * (alpha - stall), 700.0))
        e_plus = math.exp(min(m * (alpha + stall), 700.0))
        sigma = (1.0 + e_minus + e_plus) / ((1.0 + e_minus) * (1.0 + e_plus))
        sin_a = math.sin(alpha)
        flat_plate = 2.0 * math.copysign(1.0, alpha) * sin_a * sin_a * math.cos(alpha)
        linear = (1.0 - sigma) * linear + sigma * flat_plate
    c_l: float = linear + a[A_OPT_DAMPING] * a[A_CL_Q] * q_hat
    return c_l


@kernel
def forces_moments(
    a: np.ndarray,
    rho: float,
    airspeed: float,
    alpha: float,
    beta: float,
    p: float,
    q: float,
    r: float,
    phi: float,
    aileron_rad: float,
    elevator_rad: float,
    rudder_rad: float,
    u_air: float,
    induced_mps: float,
) -> tuple[float, float, float, float, float, float]:
    """Aerodynamic (F_x, F_y, F_z) [N] in body FRD and (L, M, N) [N m] about the CG.

    ``a`` is the packed aircraft (sitl.model.layout A_*); rates in rad/s, angles in rad,
    deflections in rad with the book's signs (+aileron rolls right, +elevator
    pitches up, +rudder yaws right); u_air: the air-relative velocity along body x
    [m/s]; induced_mps: the propeller's induced velocity at its disc [m/s].
    """
    qbar = 0.5 * rho * airspeed * airspeed
    qbar_s = qbar * a[A_WING_AREA]
    # the tail's dynamic pressure over the free stream's (1 outside the slipstream)
    tail = 1.0
    slipstream = a[A_TAIL_SLIPSTREAM]
    if slipstream != 0.0 and qbar > 0.0:
        wake = u_air + 2.0 * induced_mps
        tail += slipstream * (0.5 * rho * wake * wake / qbar - 1.0)
    # the alpha of the rate terms' tables, held at their ends
    rate_alpha = clip(alpha, 0.0, a[A_RATE_ALPHA_MAX])
    span, chord = a[A_SPAN], a[A_CHORD]
    # non-dimensional rates; zero below the airspeed where they are defined
    two_v = 2.0 * max(airspeed, MIN_AIRSPEED_FOR_ANGLES_MPS)
    p_hat, q_hat, r_hat = p * span / two_v, q * chord / two_v, r * span / two_v
    damping = a[A_OPT_DAMPING]

    c_lift = lift_coefficient(a, alpha, elevator_rad, q_hat)
    c_drag = (
        a[A_CD0]
        + a[A_CD_ALPHA] * alpha
        + a[A_CD_IH] * a[A_INCIDENCE]
        + a[A_CD_ELEVATOR] * elevator_rad
        + a[A_CD_INDUCED] * c_lift * c_lift
        + a[A_CD_ELEVATOR_MAGNITUDE] * abs(elevator_rad)
        + a[A_CD_BETA_MAGNITUDE] * abs(beta)
    )
    c_pitch = (
        a[A_CM0]
        + a[A_CM_ALPHA] * alpha
        + a[A_CM_IH] * a[A_INCIDENCE]
        + a[A_CM_ELEVATOR] * elevator_rad * tail
        + damping * a[A_CM_Q] * q_hat
    )
    c_side = (
        a[A_CY_BETA] * beta
        + a[A_CY_AILERON] * aileron_rad
        + a[A_CY_RUDDER] * rudder_rad
        + damping
        * (
            (a[A_CY_P] + a[A_CY_P_ALPHA] * rate_alpha) * p_hat
            + (a[A_CY_R] + a[A_CY_R_ALPHA] * rate_alpha) * r_hat
        )
    )
    c_roll = (
        a[A_CROLL_BETA] * beta
        + a[A_CROLL_AILERON] * aileron_rad
        + a[A_CROLL_RUDDER] * rudder_rad
        + a[A_OPT_DIHEDRAL] * a[A_CROLL_PHI] * phi
        + damping
        * (a[A_CROLL_P] * p_hat + (a[A_CROLL_R] + a[A_CROLL_R_ALPHA] * rate_alpha) * r_hat)
    )
    c_yaw = (
        a[A_CN_BETA] * beta
        + a[A_CN_AILERON] * aileron_rad
        + a[A_CN_RUDDER] * rudder_rad * tail
        + damping * (a[A_CN_P] * p_hat + a[A_CN_R] * r_hat)
    )

    drag, lift, side = c_drag * qbar_s, c_lift * qbar_s, c_side * qbar_s
    if a[A_WIND_AXES] != 0.0 and a[A_OPT_HIGH_ALPHA] != 0.0:
        # drag, side force and lift in wind axes, rotated to body axes by alpha and beta
        # (JSBSim's FGAerodynamics Tw2b): the drag along a sideslipping wind pushes sideways
        sin_a, cos_a = math.sin(alpha), math.cos(alpha)
        sin_b, cos_b = math.sin(beta), math.cos(beta)
        fx = -drag * cos_a * cos_b - side * cos_a * sin_b + lift * sin_a
        fy = -drag * sin_b + side * cos_b
        fz = -drag * sin_a * cos_b - side * sin_a * sin_b - lift * cos_a
    elif a[A_OPT_HIGH_ALPHA] != 0.0:
        sin_a, cos_a = math.sin(alpha), math.cos(alpha)
        fx = -drag * cos_a + lift * sin_a
        fz = -drag * sin_a - lift * cos_a
        fy = side
    else:
        fx, fy, fz = -drag, side, -lift
    # moments about the CG: the reference point's (x, 0, z) cross the force
    x_ref, z_ref = a[A_AERO_REF_X], a[A_AERO_REF_Z]
    return (
        fx,
        fy,
        fz,
        c_roll * qbar_s * span - z_ref * fy,
        c_pitch * qbar_s * chord + (z_ref * fx - x_ref * fz),
        c_yaw * qbar_s * span + x_ref * fy,
    )


@kernel
def has_alpha_rate_terms(a: np.ndarray) -> bool:
    """True when the aircraft has alpha-dot terms that are switched on (rate damping)."""
    terms: bool = a[A_OPT_DAMPING] != 0.0 and (a[A_CL_ALPHA_DOT] != 0.0 or a[A_CM_ALPHA_DOT] != 0.0)
    return terms


@kernel
def alpha_rate_loads(
    a: np.ndarray,
    rho: float,
    airspeed: float,
    alpha: float,
    u_air: float,
    w_air: float,
    u_air_dot: float,
    w_air_dot: float,
) -> tuple[float, float, float]:
    """(F_x, F_z) [N] body FRD and M [N m] about the CG of the alpha-dot terms.

    u_air_dot, w_air_dot: the body-axis air-relative accelerations [m/s^2] of every
    other load, which give alpha' = (u w' - w u') / (u^2 + w^2). The alpha-dot lift
    changes w' in turn; that linear loop is solved exactly: its lift K alpha' adds
    -K alpha' / (m sqrt(u^2 + w^2)) to alpha'. The lift acts as the other lift (rotated
    by alpha), its moment taken about the aerodynamic reference point.
    """
    speed_squared = u_air * u_air + w_air * w_air
    if airspeed < MIN_AIRSPEED_FOR_ANGLES_MPS or speed_squared <= 0.0:
        return 0.0, 0.0, 0.0
    chord = a[A_CHORD]
    qbar_s = 0.5 * rho * airspeed * airspeed * a[A_WING_AREA]
    scale = chord / (2.0 * airspeed)  # alpha' -> non-dimensional alpha' c / 2V
    alpha_dot_free = (u_air * w_air_dot - w_air * u_air_dot) / speed_squared
    lift_per_alpha_dot = qbar_s * a[A_CL_ALPHA_DOT] * scale  # K [N s/rad]
    alpha_dot = alpha_dot_free / (1.0 + lift_per_alpha_dot / (a[A_MASS] * math.sqrt(speed_squared)))
    lift = lift_per_alpha_dot * alpha_dot
    fx, fz = lift * math.sin(alpha), -lift * math.cos(alpha)
    moment = qbar_s * chord * a[A_CM_ALPHA_DOT] * scale * alpha_dot
    moment += a[A_AERO_REF_Z] * fx - a[A_AERO_REF_X] * fz
    return fx, fz, moment
