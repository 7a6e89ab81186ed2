"""The landing gear's loads on a flat field at an elevation.

A tricycle gear of three wheels (nose, left main, right main) and a set of structure
points (wing tips, tail, propeller tip, belly) that must never touch. Every point is a
fixed position r = (x, y, z) in body FRD from the CG [m]; C is the body -> NED DCM.
For each wheel, in this order:

    height         h = alt - (C r)_D - ground_alt                      [m], + above
    compression    d = -h,   rate d' = (C (v + omega x r))_D             [m, m/s]
    normal force   N = max(0, k d + c d' + k_b max(0, d - travel))  while d > 0, else 0
                   [N], along NED up; k_b = BOTTOMED_STIFFNESS_FACTOR k: past its travel
                   the strut is bottomed and only the stiff tyre gives
    wheel heading  body x turned by the steering angle delta = rudder * steering_max
                   about body z (+ rudder steers right), projected on the ground
    friction       F_along = -(mu_roll + brake mu_brake) N tanh(v_along / V_S)
                   F_side  = -mu_side N tanh(v_side / V_S)
                   v_along, v_side: the contact point's ground velocity along and
                   across the wheel heading [m/s]

The normal force is a spring and a damper that only push (JSBSim's FGLGear works the
same way); the friction is Coulomb friction smoothed by tanh over V_S, so that it is
a continuous function of the state that the RK4 step can integrate. The forces go to
body axes through C^T and give the moments r x F about the CG. The structure points
carry no force: touching the ground with one is a crash (``sitl.model.contact``), and
what happens after a crash is the caller's business.

The profile's ``[gear]`` section (``sitl.profile.gear``) packs into the gear block of
the aircraft vector (sitl.model.layout A_GEAR_BLOCK) at the offsets G_* named here.
"""

import math

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.model.layout import (
    A_GEAR_BLOCK,
    E_GROUND_ALT,
    GEAR_BLOCK_SIZE,
    NO_GROUND_ALT_M,
    U_BRAKE,
    U_RUDDER,
    X_ALT,
    X_P,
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

# --- The smoothing of Coulomb friction --------------------------------------------
# tanh(v / V_S) reaches 76% of the Coulomb force at V_S. Its slope mu N / V_S makes a
# fast, damped mode of eigenvalue about -mu g (1 + m z^2 / I_xx) / V_S: for a C172
# (mu 0.8, contact 1.3 m below the CG) about -15 / V_S [1/s]. At V_S = 0.05 m/s that is
# -290 1/s, |lambda dt| = 1.2 at the SITL step of 4 ms, inside RK4's real-axis stability
# limit of 2.79 with a margin of 2.4. A parked aircraft then settles to rest within a
# time constant m V_S / (mu N) (0.25 s on rolling friction alone); under a steady push F
# below mu N it creeps at V_S atanh(F / (mu N)) (e.g. 1.5 mm/s for 200 N of idle thrust
# against full brakes). A step above about 8 ms (or forward Euler) needs a larger V_S.
FRICTION_SPEED_SCALE_MPS = 0.05

# Stiffness of a bottomed strut over its strut spring [-]. Past its travel the strut
# sits on its stop and only the tyre gives. A sitl-bridge estimate: a tyre that gives
# about 25 mm under the C172 nose wheel's 2.7 kN static load is ~110 kN/m, 4 x JSBSim's
# 26 kN/m nose spring, and the stop is stiffer still; 10 x keeps a bottomed strut from
# sinking on and leaves the mode at 21 rad/s (omega dt = 0.08 at the SITL step).
BOTTOMED_STIFFNESS_FACTOR = 10.0

# Below this horizontal length of the wheel's heading vector the wheel points straight
# up or down (the aircraft on its nose or tail): no along/across direction exists, and
# the friction is taken along north (any direction serves; the state is a crash).
_MIN_HEADING_NORM = 1e-9

# --- Offsets in the gear block (absolute slot = A_GEAR_BLOCK + offset) ------------
G_PRESENT = 0  # 1.0: the profile has a gear; 0.0: no gear, no ground contact
G_MAX_SINK_RATE = 1  # touchdown sink rate above which the gear fails (crash) [m/s]
G_N_STRUCTURE = 2  # number of structure points packed [-]
G_WHEELS = 3  # first wheel; each wheel has WHEEL_SIZE slots:
W_X = 0  # contact point, body FRD from the CG [m] (the uncompressed tyre bottom)
W_Y = 1
W_Z = 2
W_STIFFNESS = 3  # spring k [N/m]
W_DAMPING = 4  # damper c [N s/m]
W_ROLLING_FRICTION = 5  # mu_roll along the wheel [-]
W_SIDE_FRICTION = 6  # mu_side across the wheel (cornering, saturated) [-]
W_BRAKE_FRICTION = 7  # mu_brake added along the wheel at brake = 1 [-]
W_STEERING_MAX = 8  # steering angle for rudder +1 [rad], + steers right
W_TRAVEL = 9  # compression at which the strut bottoms [m]; 0: no stop
WHEEL_SIZE = 10
WHEEL_NOSE = 0
WHEEL_LEFT = 1
WHEEL_RIGHT = 2
N_WHEELS = 3
WHEEL_NAMES = ("nose", "left", "right")
G_STRUCTURE = G_WHEELS + N_WHEELS * WHEEL_SIZE  # first structure point, x, y, z [m]
POINT_SIZE = 3
MAX_STRUCTURE_POINTS = 10
# touchdown sink rate above which a landing is heavy (not a crash) [m/s]
G_HEAVY_SINK_RATE = G_STRUCTURE + MAX_STRUCTURE_POINTS * POINT_SIZE
assert G_STRUCTURE + MAX_STRUCTURE_POINTS * POINT_SIZE <= GEAR_BLOCK_SIZE


# --- The wheel forces -------------------------------------------------------------
@kernel
def _wheel_loads(
    x: np.ndarray,
    u: np.ndarray,
    a: np.ndarray,
    slot: int,
    dcm: frames.Dcm,
    ground_alt_m: float,
) -> tuple[float, float, float, float, float, float, float]:
    """One wheel's (F_x, F_y, F_z) [N] body FRD, (L, M, N) [N m] about the CG, normal N [N]."""
    c11, c12, _, c21, c22, _, c31, c32, c33 = dcm
    rx, ry, rz = a[slot + W_X], a[slot + W_Y], a[slot + W_Z]
    compression = ground_alt_m - x[X_ALT] + c31 * rx + c32 * ry + c33 * rz
    if compression <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # velocity of the contact point over the ground: v + omega x r, to NED
    p, q, r = x[X_P], x[X_Q], x[X_R]
    vx = x[X_U] + q * rz - r * ry
    vy = x[X_V] + r * rx - p * rz
    vz = x[X_W] + p * ry - q * rx
    vn, ve, vd = frames.body_to_ned(dcm, vx, vy, vz)
    stiffness = a[slot + W_STIFFNESS]
    normal = stiffness * compression + a[slot + W_DAMPING] * vd
    travel = a[slot + W_TRAVEL]
    if 0.0 < travel < compression:  # bottomed: the tyre alone takes the rest
        normal += BOTTOMED_STIFFNESS_FACTOR * stiffness * (compression - travel)
    if normal <= 0.0:  # the damper may slow the extension but never pull the wheel down
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # the wheel's heading on the ground plane (unit vector hn, he; across: -he, hn)
    steering = u[U_RUDDER] * a[slot + W_STEERING_MAX]
    if steering != 0.0:
        cos_s, sin_s = math.cos(steering), math.sin(steering)
        hn, he = c11 * cos_s + c12 * sin_s, c21 * cos_s + c22 * sin_s
    else:
        hn, he = c11, c21
    norm = math.hypot(hn, he)
    if norm > _MIN_HEADING_NORM:
        hn, he = hn / norm, he / norm
    else:
        hn, he = 1.0, 0.0
    v_along = vn * hn + ve * he
    v_side = ve * hn - vn * he
    mu_along = a[slot + W_ROLLING_FRICTION] + u[U_BRAKE] * a[slot + W_BRAKE_FRICTION]
    f_along = -mu_along * normal * math.tanh(v_along / FRICTION_SPEED_SCALE_MPS)
    f_side = -a[slot + W_SIDE_FRICTION] * normal * math.tanh(v_side / FRICTION_SPEED_SCALE_MPS)
    fn = f_along * hn - f_side * he
    fe = f_along * he + f_side * hn
    # to body axes (C^T) and the moment r x F about the CG
    fx, fy, fz = frames.ned_to_body(dcm, fn, fe, -normal)
    return fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx, normal


@kernel
def gear_loads(
    x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """Forces [N] in body FRD and moments [N m] about the CG from the wheels on the ground.

    Zero without a gear (a[G_PRESENT] = 0) or without ground (E_GROUND_ALT at
    NO_GROUND_ALT_M). Uses the rudder (nose-wheel steering) and the brake of u.
    """
    ground = e[E_GROUND_ALT]
    if a[A_GEAR_BLOCK + G_PRESENT] == 0.0 or ground <= NO_GROUND_ALT_M:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dcm = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    fx = fy = fz = roll_m = pitch_m = yaw_m = 0.0
    for i in range(N_WHEELS):
        wx, wy, wz, wl, wm, wn, _ = _wheel_loads(
            x, u, a, A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE, dcm, ground
        )
        fx += wx
        fy += wy
        fz += wz
        roll_m += wl
        pitch_m += wm
        yaw_m += wn
    return fx, fy, fz, roll_m, pitch_m, yaw_m


@kernel
def wheel_normal_forces(x: np.ndarray, u: np.ndarray, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The normal force [N] on each wheel (nose, left, right); zeros off the ground."""
    out = np.zeros(N_WHEELS)
    ground = e[E_GROUND_ALT]
    if a[A_GEAR_BLOCK + G_PRESENT] == 0.0 or ground <= NO_GROUND_ALT_M:
        return out
    dcm = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
    for i in range(N_WHEELS):
        out[i] = _wheel_loads(x, u, a, A_GEAR_BLOCK + G_WHEELS + i * WHEEL_SIZE, dcm, ground)[6]
    return out
