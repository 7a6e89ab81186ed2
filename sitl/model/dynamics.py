"""The pure derivative function of the aircraft: x' = f(x, u, aircraft, environment).

One call is one pass of the recipe, in this order:
environment (air, wind) -> propulsion -> aerodynamics -> landing gear -> rigid body
(with gravity) -> attitude kinematics -> navigator. No clocks, I/O or globals: the
same inputs always give the same rates, and the integrators in sitl.model.integrators
advance it.
"""

import math

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.environment import atmosphere
from sitl.model import aerodynamics, gear, navigator, rigid_body
from sitl.model.layout import (
    A_AILERON_MAX,
    A_DAMP_P,
    A_DAMP_Q,
    A_DAMP_R,
    A_ELEVATOR_MAX_DOWN,
    A_ELEVATOR_MAX_UP,
    A_IXX,
    A_IXZ,
    A_IYY,
    A_IZZ,
    A_MASS,
    A_OPT_DAMPING,
    A_RUDDER_MAX,
    A_THRUST_Z,
    E_ATMOSPHERE,
    E_EARTH,
    E_WIND_D,
    E_WIND_E,
    E_WIND_N,
    N_STATE,
    U_AILERON,
    U_ELEVATOR,
    U_RUDDER,
    X_ALT,
    X_EAST,
    X_LAT,
    X_LON,
    X_NORTH,
    X_P,
    X_POWER_SETTING,
    X_PROP_SPEED,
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
from sitl.model.powerplant import propulsion


@kernel
def deflections_rad(u: np.ndarray, a: np.ndarray) -> tuple[float, float, float]:
    """Surface deflections [rad] (aileron, elevator, rudder) of the normalised controls."""
    elevator = u[U_ELEVATOR]
    elevator_max = a[A_ELEVATOR_MAX_UP] if elevator >= 0.0 else a[A_ELEVATOR_MAX_DOWN]
    return u[U_AILERON] * a[A_AILERON_MAX], elevator * elevator_max, u[U_RUDDER] * a[A_RUDDER_MAX]


@kernel
def loads(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[float, float, float, float, float, float, float, float]:
    """All external loads but gravity, summed, and the propulsion's state rates.

    Returns (F_x, F_y, F_z) [N] in body FRD, (L, M, N) [N m] about the CG, and
    (X_PROP_SPEED', X_POWER_SETTING').

    The order is the recipe's: the air (density, wind) -> propulsion -> aerodynamics
    (the tail in the propeller's slipstream) -> landing gear.
    """
    c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    # the air: density at altitude, air-relative velocity in body axes (v - C^T wind)
    _, _, rho = atmosphere.air(int(e[E_ATMOSPHERE]), x[X_ALT])
    wind_u, wind_v, wind_w = frames.ned_to_body(c, e[E_WIND_N], e[E_WIND_E], e[E_WIND_D])
    airspeed, alpha, beta = aerodynamics.flow_angles(
        x[X_U] - wind_u, x[X_V] - wind_v, x[X_W] - wind_w
    )

    # propulsion: thrust along body x, its line A_THRUST_Z below the CG (0 in the book)
    thrust, torque, prop_speed_dot, power_setting_dot = propulsion.propulsion_loads(
        x, u, a, e, airspeed, rho
    )
    u_air = x[X_U] - wind_u
    induced = propulsion.induced_velocity_mps(a, thrust, u_air, rho)

    # aerodynamics (the book's roll feedback needs the roll angle; the tail's moments
    # the slipstream)
    phi = math.atan2(c[7], c[8])
    aileron, elevator, rudder = deflections_rad(u, a)
    fx, fy, fz, roll_m, pitch_m, yaw_m = aerodynamics.forces_moments(
        a, rho, airspeed, alpha, beta, x[X_P], x[X_Q], x[X_R], phi, aileron, elevator, rudder,
        u_air, induced,
    )  # fmt: skip
    fx += thrust
    roll_m += torque
    pitch_m += a[A_THRUST_Z] * thrust

    # landing gear on the ground
    gfx, gfy, gfz, gl, gm, gn = gear.gear_loads(x, u, a, e)
    fx, fy, fz = fx + gfx, fy + gfy, fz + gfz
    roll_m, pitch_m, yaw_m = roll_m + gl, pitch_m + gm, yaw_m + gn

    # the alpha-dot terms, from the air-relative accelerations all the others give
    # (v_air' = F / m + g - omega x v_air in body axes, the wind steady)
    if aerodynamics.has_alpha_rate_terms(a):
        g = navigator.gravity_mps2(int(e[E_EARTH]), x[X_LAT], x[X_ALT])
        v_air, w_air = x[X_V] - wind_v, x[X_W] - wind_w
        mass = a[A_MASS]
        u_air_dot = fx / mass + c[6] * g - (x[X_Q] * w_air - x[X_R] * v_air)
        w_air_dot = fz / mass + c[8] * g - (x[X_P] * v_air - x[X_Q] * u_air)
        afx, afz, am = aerodynamics.alpha_rate_loads(
            a, rho, airspeed, alpha, u_air, w_air, u_air_dot, w_air_dot
        )
        fx, fz, pitch_m = fx + afx, fz + afz, pitch_m + am
    return fx, fy, fz, roll_m, pitch_m, yaw_m, prop_speed_dot, power_setting_dot


@kernel
def derivatives(x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """State rates x' (layout sitl.model.layout X_*) of state x under controls u.

    a: packed aircraft (A_*), e: packed environment (E_*). Controls are taken as
    given: clipping and validation are the caller's (sitl.sim.simulation).
    """
    q0, q1, q2, q3 = x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3]
    c = frames.quaternion_to_dcm(q0, q1, q2, q3)
    ub, vb, wb = x[X_U], x[X_V], x[X_W]
    p, q, r = x[X_P], x[X_Q], x[X_R]

    fx, fy, fz, roll_m, pitch_m, yaw_m, prop_speed_dot, power_setting_dot = loads(x, u, a, e)

    # rigid body, with gravity along NED down in body axes
    g = navigator.gravity_mps2(int(e[E_EARTH]), x[X_LAT], x[X_ALT])
    u_dot, v_dot, w_dot, p_dot, q_dot, r_dot = rigid_body.accelerations(
        a[A_MASS],
        a[A_IXX],
        a[A_IYY],
        a[A_IZZ],
        a[A_IXZ],
        ub,
        vb,
        wb,
        p,
        q,
        r,
        c[6] * g,
        c[7] * g,
        c[8] * g,
        fx,
        fy,
        fz,
        roll_m,
        pitch_m,
        yaw_m,
    )
    # the book's rate feedback, subtracted before the rates are integrated
    damping = a[A_OPT_DAMPING]
    p_dot -= damping * a[A_DAMP_P] * p
    q_dot -= damping * a[A_DAMP_Q] * q
    r_dot -= damping * a[A_DAMP_R] * r

    # kinematics and navigator
    dq0, dq1, dq2, dq3 = frames.quaternion_rates(q0, q1, q2, q3, p, q, r)
    vn, ve, vd = frames.body_to_ned(c, ub, vb, wb)
    lat_dot, lon_dot, alt_dot = navigator.position_rates(
        int(e[E_EARTH]), x[X_LAT], x[X_ALT], vn, ve, vd
    )

    xdot = np.empty(N_STATE)
    xdot[X_U], xdot[X_V], xdot[X_W] = u_dot, v_dot, w_dot
    xdot[X_P], xdot[X_Q], xdot[X_R] = p_dot, q_dot, r_dot
    xdot[X_Q0], xdot[X_Q1], xdot[X_Q2], xdot[X_Q3] = dq0, dq1, dq2, dq3
    xdot[X_NORTH], xdot[X_EAST] = vn, ve
    xdot[X_LAT], xdot[X_LON], xdot[X_ALT] = lat_dot, lon_dot, alt_dot
    xdot[X_PROP_SPEED], xdot[X_POWER_SETTING] = prop_speed_dot, power_setting_dot
    return xdot


@kernel
def specific_force_mps2(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[float, float, float]:
    """What an accelerometer at the CG measures [m/s^2], body FRD.

    The non-gravitational force over the mass: about (0, 0, -g) at rest on the ground.
    """
    fx, fy, fz, _, _, _, _, _ = loads(x, u, a, e)
    mass = a[A_MASS]
    return fx / mass, fy / mass, fz / mass
