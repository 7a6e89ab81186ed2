"""The rigid body: the book's six equations of motion in body axes.

    m (U' - V R + W Q) = -m g sin(theta)            + F_x
    m (V' + U R - W P) =  m g cos(theta) sin(phi)   + F_y
    m (W' - U Q + V P) =  m g cos(theta) cos(phi)   + F_z
    Ixx P' - Ixz R' - Ixz P Q + (Izz - Iyy) R Q   = L
    Iyy Q' + (Ixx - Izz) P R + Ixz (P^2 - R^2)    = M
    Izz R' - Ixz P' + (Iyy - Ixx) P Q + Ixz Q R   = N
The aircraft is symmetric about its x-z plane, so Ixz is the only product of
inertia; P' and R' are coupled through it and solved together (a 2x2 system).
Gravity enters as its body-frame components (the third row of the body -> NED DCM
times g), which equal the book's sin/cos forms above.
"""

from sitl.compile.jit import kernel


@kernel
def accelerations(
    mass: float,
    ixx: float,
    iyy: float,
    izz: float,
    ixz: float,
    u: float,
    v: float,
    w: float,
    p: float,
    q: float,
    r: float,
    gx: float,
    gy: float,
    gz: float,
    fx: float,
    fy: float,
    fz: float,
    roll_moment: float,
    pitch_moment: float,
    yaw_moment: float,
) -> tuple[float, float, float, float, float, float]:
    """(U', V', W') [m/s^2] and (P', Q', R') [rad/s^2] in body FRD.

    g* is gravity in body axes [m/s^2], f* the sum of external forces [N] and the
    moments [N m] are about body axes through the CG.
    """
    u_dot = v * r - w * q + gx + fx / mass
    v_dot = w * p - u * r + gy + fy / mass
    w_dot = u * q - v * p + gz + fz / mass
    # Ixx P' - Ixz R' = a ;  -Ixz P' + Izz R' = c
    a = roll_moment + ixz * p * q - (izz - iyy) * r * q
    c = yaw_moment - (iyy - ixx) * p * q - ixz * q * r
    det = ixx * izz - ixz * ixz
    p_dot = (izz * a + ixz * c) / det
    r_dot = (ixz * a + ixx * c) / det
    q_dot = (pitch_moment - (ixx - izz) * p * r - ixz * (p * p - r * r)) / iyy
    return u_dot, v_dot, w_dot, p_dot, q_dot, r_dot
