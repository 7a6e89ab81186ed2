"""Derived outputs of a state: what a pilot, a log or a CSV reads (no new physics)."""

import math

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.model import aerodynamics
from sitl.model.layout import E_WIND_D, E_WIND_E, E_WIND_N, X_Q0, X_Q1, X_Q2, X_Q3, X_U, X_V, X_W

# Slots of the outputs vector
O_AIRSPEED = 0  # true airspeed [m/s]
O_ALPHA = 1  # angle of attack [rad]
O_BETA = 2  # sideslip [rad]
O_VN = 3  # velocity over the ground, NED [m/s]
O_VE = 4
O_VD = 5
O_ROLL = 6  # the book's Euler angles [rad]
O_PITCH = 7
O_HEADING = 8  # true heading in [0, 2 pi) [rad]
N_OUTPUTS = 9


@kernel
def flight_outputs(x: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Airspeed, flow angles, NED velocity and Euler angles of state x in environment e."""
    c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    ub, vb, wb = x[X_U], x[X_V], x[X_W]
    wind_u, wind_v, wind_w = frames.ned_to_body(c, e[E_WIND_N], e[E_WIND_E], e[E_WIND_D])
    airspeed, alpha, beta = aerodynamics.flow_angles(ub - wind_u, vb - wind_v, wb - wind_w)
    roll, pitch, yaw = frames.quaternion_to_euler(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    out = np.empty(N_OUTPUTS)
    out[O_AIRSPEED], out[O_ALPHA], out[O_BETA] = airspeed, alpha, beta
    out[O_VN], out[O_VE], out[O_VD] = frames.body_to_ned(c, ub, vb, wb)
    out[O_ROLL], out[O_PITCH] = roll, pitch
    out[O_HEADING] = yaw % (2.0 * math.pi)
    return out
