"""Small vector kernels of the estimator: cross product, norm, body <-> NED rotation.

Vectors are 3-tuples; ``dcm`` is the row-major body -> NED matrix of
``sitl.frames.quaternion_to_dcm``. ``rotate``/``rotate_back`` are the estimator's one
pair of rotations by such a matrix (frames.py has no matrix-times-vector kernel yet;
the same arithmetic, term for term, as a body_to_ned/ned_to_body pair there would be).
"""

import math

from sitl import frames
from sitl.compile.jit import kernel

Vector = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
ZERO: Vector = (0.0, 0.0, 0.0)


@kernel
def cross(a: Vector, b: Vector) -> Vector:
    """The cross product a x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def norm(a: Vector) -> float:
    """The Euclidean length of a."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@kernel
def rotate(dcm: tuple[float, ...], v: Vector) -> Vector:
    """C v: a body FRD vector in NED, C the body -> NED matrix."""
    return (
        dcm[0] * v[0] + dcm[1] * v[1] + dcm[2] * v[2],
        dcm[3] * v[0] + dcm[4] * v[1] + dcm[5] * v[2],
        dcm[6] * v[0] + dcm[7] * v[1] + dcm[8] * v[2],
    )


@kernel
def rotate_back(dcm: tuple[float, ...], v: Vector) -> Vector:
    """C^T v: a NED vector in body FRD, C the body -> NED matrix."""
    return (
        dcm[0] * v[0] + dcm[3] * v[1] + dcm[6] * v[2],
        dcm[1] * v[0] + dcm[4] * v[1] + dcm[7] * v[2],
        dcm[2] * v[0] + dcm[5] * v[1] + dcm[8] * v[2],
    )


@kernel
def euler_wrapped(q0: float, q1: float, q2: float, q3: float) -> Vector:
    """(roll, pitch, heading wrapped into [-pi, pi)) [rad] of a body -> NED quaternion.

    ``frames.quaternion_to_euler`` and ``frames.wrap_pi`` of its heading.
    """
    roll, pitch, heading = frames.quaternion_to_euler(q0, q1, q2, q3)
    return roll, pitch, frames.wrap_pi(heading)
