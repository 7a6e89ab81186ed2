"""Small vector kernels of the estimator: cross product, norm, wrapped Euler angles.

Vectors are 3-tuples; rotations between body FRD and NED are ``sitl.frames``'
``body_to_ned``/``ned_to_body`` on the row-major matrix of
``sitl.frames.quaternion_to_dcm``.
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
def euler_wrapped(q0: float, q1: float, q2: float, q3: float) -> Vector:
    """(roll, pitch, heading wrapped into [-pi, pi)) [rad] of a body -> NED quaternion.

    ``frames.quaternion_to_euler`` and ``frames.wrap_pi`` of its heading.
    """
    roll, pitch, heading = frames.quaternion_to_euler(q0, q1, q2, q3)
    return roll, pitch, frames.wrap_pi(heading)
