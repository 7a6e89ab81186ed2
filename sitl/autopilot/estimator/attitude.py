"""The attitude filter: a Mahony complementary filter on the gyroscope.

Mahony, Hamel & Pflimlin, "Nonlinear complementary filters on the special orthogonal
group", IEEE TAC 53(5), 2008: the gyroscope integrated with a proportional and an
integral (gyro bias) correction from

- gravity, from the accelerometer *compensated by the GPS acceleration*
  (``gps_gravity``; the method of ArduPilot's AP_AHRS_DCM, "drift correction"), or
  without a recent fix the raw accelerometer, but only within a few per cent of 1 g
  (straight flight); in turns the attitude then coasts on the bias-corrected gyro;
- the magnetometer, for heading only: the body field levelled with the estimated
  attitude and compared with the WMM2025 field's horizontal direction at the position
  (the declination), so the heading is TRUE heading; the correction acts about NED
  down alone and cannot disturb roll and pitch.

``mahony_step`` is one step at the IMU rate (a kernel); ``aligned_quaternion`` the
coarse alignment from one accelerometer and one magnetometer sample.
"""

import math

import numpy as np

from sitl import frames
from sitl.autopilot.estimator.config import EstimatorConfig
from sitl.autopilot.estimator.geometry import ZERO, Quaternion, Vector, cross, norm
from sitl.compile.jit import kernel

# What mahony_step is given (bits of its ``inputs``)
MAHONY_ACCEL = 1  # an accelerometer sample (else no gravity reference, no propagation)
MAHONY_MAG = 2  # a magnetometer sample (else no heading reference)
MAHONY_GPS_GRAVITY = 4  # a recent GPS-compensated gravity (else the raw specific force)
# Slots of the gains array (EstimatorConfig's, in this order)
(
    G_KP,
    G_KI,
    G_KH,
    G_TURN_FRACTION,
    G_GRAVITY_GATE,
    G_RAW_GATE,
    G_BIAS_LIMIT,
    G_BIAS_MAX_RATE,
    G_BIAS_MAX_ERROR,
) = range(9)


def mahony_gains(config: EstimatorConfig) -> np.ndarray:
    """``mahony_step``'s gains and gates of ``config`` in their G_* slots."""
    c = config
    out = np.empty(9)
    out[G_KP], out[G_KI], out[G_KH] = c.attitude_kp_per_s, c.attitude_ki_per_s2, c.heading_kp_per_s
    out[G_TURN_FRACTION] = c.turn_heading_gain_fraction
    out[G_GRAVITY_GATE] = c.gravity_gate_fraction
    out[G_RAW_GATE] = c.raw_gravity_gate_fraction
    out[G_BIAS_LIMIT] = c.gyro_bias_limit_radps
    out[G_BIAS_MAX_RATE] = c.bias_learning_max_rate_radps
    out[G_BIAS_MAX_ERROR] = c.bias_learning_max_error
    return out


def aligned_quaternion(accel: Vector, mag: Vector, declination_rad: float) -> Quaternion:
    """Coarse alignment: roll and pitch from gravity, true heading from the field.

    ``accel``: specific force [m/s^2, body FRD] at rest; ``mag``: field [G, body FRD];
    the declination [rad] turns the magnetic heading into the true one.
    """
    fx, fy, fz = accel
    roll = math.atan2(-fy, -fz)
    pitch = math.atan2(fx, math.hypot(fy, fz))
    dcm = frames.quaternion_to_dcm(*frames.euler_to_quaternion(roll, pitch, 0.0))
    mn, me, _ = frames.body_to_ned(dcm, mag[0], mag[1], mag[2])
    heading = math.atan2(-me, mn) + declination_rad
    return frames.euler_to_quaternion(roll, pitch, heading)


@kernel
def integrate_quaternion(q: Quaternion, rates: Vector, dt: float) -> Quaternion:
    """The quaternion advanced by body rates [rad/s] over dt [s], exactly; normalised."""
    p, r_q, r = rates
    angle = math.sqrt(p * p + r_q * r_q + r * r) * dt
    if angle < 1e-12:
        return q
    half = 0.5 * angle
    s = math.sin(half) / (angle / dt)
    d0, d1, d2, d3 = math.cos(half), p * s, r_q * s, r * s
    q0, q1, q2, q3 = q
    o0 = q0 * d0 - q1 * d1 - q2 * d2 - q3 * d3
    o1 = q0 * d1 + q1 * d0 + q2 * d3 - q3 * d2
    o2 = q0 * d2 - q1 * d3 + q2 * d0 + q3 * d1
    o3 = q0 * d3 + q1 * d2 - q2 * d1 + q3 * d0
    size = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2 + o3 * o3)
    if o0 < 0.0:  # one hemisphere, w >= 0
        size = -size
    return (o0 / size, o1 / size, o2 / size, o3 / size)


@kernel
def mahony_step(
    q: Quaternion,
    bias: Vector,
    gyro: Vector,
    accel: Vector,
    mag: Vector,
    gps_gravity_ned: Vector,
    inputs: int,
    gravity: float,
    declination_rad: float,
    gains: np.ndarray,
    dt: float,
) -> tuple[Quaternion, Vector, Vector, Vector]:
    """One Mahony step over dt [s] (module docstring): (q, gyro bias, rates, f NED).

    References: gravity (the GPS-compensated one when given, in NED [m/s^2], else
    minus the specific force ``accel`` [m/s^2, body], gated near 1 g) and the heading
    of the levelled field ``mag`` [G, body] against the declination [rad]. The bias
    [rad/s] is learnt only in straight, unaccelerated flight. Returns the new
    attitude, bias, the bias-corrected rates [rad/s] and the specific force rotated
    into NED with the new attitude [m/s^2] (zero without ``accel``).
    """
    has_accel = (inputs & MAHONY_ACCEL) != 0
    dcm = frames.quaternion_to_dcm(q[0], q[1], q[2], q[3])
    gx = gy = gz = 0.0
    if has_accel:  # measured x estimated down direction, body; zero when gated
        if inputs & MAHONY_GPS_GRAVITY:
            down = frames.ned_to_body(
                dcm, gps_gravity_ned[0], gps_gravity_ned[1], gps_gravity_ned[2]
            )
            gate = gains[G_GRAVITY_GATE]
        else:
            down = (-accel[0], -accel[1], -accel[2])
            gate = gains[G_RAW_GATE]
        size = norm(down)
        if not abs(size - gravity) > gate * gravity:
            measured = (down[0] / size, down[1] / size, down[2] / size)
            gx, gy, gz = cross(measured, (dcm[6], dcm[7], dcm[8]))  # C^T (0, 0, 1)
    mx = my = mz = 0.0
    if inputs & MAHONY_MAG:  # heading correction about NED down only, into the body
        mn, me, _ = frames.body_to_ned(dcm, mag[0], mag[1], mag[2])
        # (not math.hypot: numba's and CPython's differ in the last bit now and then)
        size = math.sqrt(mn * mn + me * me)
        if size != 0.0:
            ref_n, ref_e = math.cos(declination_rad), math.sin(declination_rad)
            yaw_error = (mn * ref_e - me * ref_n) / size
            mx, my, mz = frames.ned_to_body(dcm, 0.0, 0.0, yaw_error)
    kp, kh, ki = gains[G_KP], gains[G_KH], gains[G_KI]
    # the raw specific force within the raw gravity gate of 1 g: straight flight
    near_one_g = has_accel and (abs(norm(accel) - gravity) <= gains[G_RAW_GATE] * gravity)
    if has_accel and not near_one_g:
        kh *= gains[G_TURN_FRACTION]
    limit = gains[G_BIAS_LIMIT]
    error = math.sqrt(gx * gx + gy * gy + gz * gz + mx * mx + my * my + mz * mz)
    # the bias integrator runs in straight, unaccelerated flight only: in a turn the
    # references are rotated by the estimate itself (the GPS gravity by the heading,
    # the levelled field by the tilt, through the dip), and it would learn that
    # coupling as a bias; PX4's attitude_estimator_q likewise below a spin rate
    if error < gains[G_BIAS_MAX_ERROR] and (near_one_g and not norm(gyro) > gains[G_BIAS_MAX_RATE]):
        bias = (
            min(limit, max(-limit, bias[0] - ki * (gx + mx) * dt)),
            min(limit, max(-limit, bias[1] - ki * (gy + my) * dt)),
            min(limit, max(-limit, bias[2] - ki * (gz + mz) * dt)),
        )
    rates = (gyro[0] - bias[0], gyro[1] - bias[1], gyro[2] - bias[2])
    corrected = (
        rates[0] + kp * gx + kh * mx,
        rates[1] + kp * gy + kh * my,
        rates[2] + kp * gz + kh * mz,
    )
    q = integrate_quaternion(q, corrected, dt)
    f_ned = ZERO
    if has_accel:
        f_ned = frames.body_to_ned(
            frames.quaternion_to_dcm(q[0], q[1], q[2], q[3]), accel[0], accel[1], accel[2]
        )
    return q, bias, rates, f_ned
