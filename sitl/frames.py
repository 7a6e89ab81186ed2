"""Frame conversions between body FRD and local NED, written once.

A unit quaternion q = (q0, q1, q2, q3) = (w, x, y, z) rotates body vectors into NED.
Its direction cosine matrix C (``quaternion_to_dcm``, ``dcm_body_to_ned``) is kept
row-major as the 9-tuple (c11, c12, c13, c21, ..., c33); ``body_to_ned`` applies C
to a vector and ``ned_to_body`` its transpose C^T.
Euler angles follow the book: roll phi (right wing down +), pitch theta (nose up +),
yaw psi (true heading, clockwise from north), applied in the order psi, theta, phi.
"""

import math

from sitl.compile.jit import kernel

# Gain of the norm correction [1/s]: slow against the body rates, fast against drift.
QUATERNION_NORM_GAIN_PER_S = 1.0

# The row-major body -> NED direction cosine matrix (c11, c12, c13, c21, ..., c33).
Dcm = tuple[float, float, float, float, float, float, float, float, float]


@kernel
def dcm_body_to_ned(phi: float, theta: float, psi: float) -> Dcm:
    """The book's direction cosine matrix, body -> NED, row-major (c11, c12, ..., c33)."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    spsi, cpsi = math.sin(psi), math.cos(psi)
    return (
        cth * cpsi,
        sphi * sth * cpsi - cphi * spsi,
        cphi * sth * cpsi + sphi * spsi,
        cth * spsi,
        sphi * sth * spsi + cphi * cpsi,
        cphi * sth * spsi - sphi * cpsi,
        -sth,
        sphi * cth,
        cphi * cth,
    )


@kernel
def quaternion_to_dcm(q0: float, q1: float, q2: float, q3: float) -> Dcm:
    """Body -> NED rotation matrix of a unit quaternion, row-major (c11, c12, ..., c33)."""
    return (
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2.0 * (q1 * q2 - q0 * q3),
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q1 * q2 + q0 * q3),
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2.0 * (q2 * q3 - q0 * q1),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q2 * q3 + q0 * q1),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    )


@kernel
def body_to_ned(c: Dcm, x: float, y: float, z: float) -> tuple[float, float, float]:
    """The body FRD vector (x, y, z) in NED: C v, C the row-major body -> NED matrix ``c``."""
    return (
        c[0] * x + c[1] * y + c[2] * z,
        c[3] * x + c[4] * y + c[5] * z,
        c[6] * x + c[7] * y + c[8] * z,
    )


@kernel
def ned_to_body(c: Dcm, north: float, east: float, down: float) -> tuple[float, float, float]:
    """The NED vector (north, east, down) in body FRD: C^T v, C as in ``body_to_ned``."""
    return (
        c[0] * north + c[3] * east + c[6] * down,
        c[1] * north + c[4] * east + c[7] * down,
        c[2] * north + c[5] * east + c[8] * down,
    )


@kernel
def euler_to_quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the book's Euler angles [rad]."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


@kernel
def quaternion_to_euler(q0: float, q1: float, q2: float, q3: float) -> tuple[float, float, float]:
    """The book's Euler angles [rad] of a unit quaternion: phi, theta in [-pi/2, pi/2], psi.

    theta comes from atan2 (accurate near the vertical, unlike asin). At theta =
    +-90 deg only phi -+ psi is defined: psi is then taken as 0 and phi carries the
    rest, so that the angles always reproduce the quaternion's DCM.
    """
    c11 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    c21 = 2.0 * (q1 * q2 + q0 * q3)
    c31 = 2.0 * (q1 * q3 - q0 * q2)
    c12 = 2.0 * (q1 * q2 - q0 * q3)
    c22 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    c13 = 2.0 * (q1 * q3 + q0 * q2)
    c23 = 2.0 * (q2 * q3 - q0 * q1)
    horizontal = math.hypot(c11, c21)  # |cos theta| |q|^2
    theta = math.atan2(-c31, horizontal)
    norm2 = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    psi = math.atan2(c21, c11) if horizontal > _VERTICAL_TOLERANCE * norm2 else 0.0
    s, c = math.sin(psi), math.cos(psi)
    phi = math.atan2(c13 * s - c23 * c, c22 * c - c12 * s)
    return phi, theta, psi


# Below this |cos theta| the heading is not separable from the roll (the vertical).
_VERTICAL_TOLERANCE = 1e-12


@kernel
def quaternion_rates(
    q0: float, q1: float, q2: float, q3: float, p: float, q: float, r: float
) -> tuple[float, float, float, float]:
    """Quaternion kinematics q' = q (x) (0, p, q, r) / 2, body rates in rad/s.

    A small restoring term pulls |q| back to 1 between renormalisations
    (the usual "Baumgarte" correction: gain in 1/s).
    """
    correction = QUATERNION_NORM_GAIN_PER_S * (1.0 - (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3))
    return (
        0.5 * (-q1 * p - q2 * q - q3 * r) + correction * q0,
        0.5 * (q0 * p + q2 * r - q3 * q) + correction * q1,
        0.5 * (q0 * q - q1 * r + q3 * p) + correction * q2,
        0.5 * (q0 * r + q1 * q - q2 * p) + correction * q3,
    )


@kernel
def wrap_pi(angle_rad: float) -> float:
    """An angle [rad] wrapped into [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def euler_rates(
    phi: float, theta: float, p: float, q: float, r: float
) -> tuple[float, float, float]:
    """The Euler angles' rates (phi', theta', psi') [rad/s] of body rates p, q, r [rad/s].

    The kinematic equations of the book's 3-2-1 angles: phi' = p + (q sin phi + r cos phi)
    tan theta, theta' = q cos phi - r sin phi, psi' = (q sin phi + r cos phi) / cos theta
    (singular at theta = +-90 deg, where the heading is not defined).
    """
    s, c = math.sin(phi), math.cos(phi)
    turn = q * s + r * c
    return p + turn * math.tan(theta), q * c - r * s, turn / math.cos(theta)
