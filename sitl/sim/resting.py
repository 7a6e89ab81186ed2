"""The aircraft at rest on its wheels on the field: the start on a runway.

Newton's method on the model's own gear loads (``sitl.model.gear``) finds the
altitude, roll and pitch at which the wheels carry the weight with no moment.
"""

import math

import numpy as np

from sitl import frames
from sitl.environment.conditions import Environment
from sitl.model import navigator
from sitl.model.gear import gear_loads, wheel_normal_forces
from sitl.model.layout import (
    A_MASS,
    E_EARTH,
    N_CONTROLS,
    N_STATE,
    X_ALT,
    X_LAT,
    X_LON,
    X_Q0,
    X_Q1,
    X_Q2,
    X_Q3,
)
from sitl.model.state import State
from sitl.profile.aircraft import AircraftProfile

REST_MAX_ITERATIONS = 50
REST_TOLERANCE = 1e-10  # on the residual force and moments, over the weight [-, m]
REST_FD_STEP = 1e-7  # finite-difference step on altitude [m] and angles [rad]


class RestingStateError(ValueError):
    """No rest on the gear exists (no gear, no ground) or none was found."""


def resting_state(
    aircraft: AircraftProfile,
    environment: Environment,
    lat_deg: float = 0.0,
    lon_deg: float = 0.0,
    heading_deg: float = 0.0,
) -> State:
    """The aircraft at rest on its wheels on the field, heading ``heading_deg`` [deg].

    Solves altitude, roll and pitch so that the wheels' normal forces carry the
    weight with no moment about the CG (Newton's method on the model's own
    gear_loads, no velocity, no controls): deterministic, and the state the
    simulation holds still. The engine states stay 0 (engine stopped).
    """
    if environment.ground_alt_m is None:
        raise RestingStateError("resting_state needs an environment with ground_alt_m")
    if not aircraft.gear.present:
        raise RestingStateError(f"{aircraft.name} has no [gear] section")
    a = aircraft.pack()
    e = environment.pack()
    u = np.zeros(N_CONTROLS)
    lat, lon, psi = math.radians(lat_deg), math.radians(lon_deg), math.radians(heading_deg)
    weight_n = a[A_MASS] * navigator.gravity_mps2(int(e[E_EARTH]), lat, environment.ground_alt_m)

    def build(z: np.ndarray) -> np.ndarray:
        x = np.zeros(N_STATE)
        x[X_Q0 : X_Q3 + 1] = frames.euler_to_quaternion(z[1], z[2], psi)
        x[X_ALT] = z[0]
        x[X_LAT], x[X_LON] = lat, lon
        return x

    def residual(z: np.ndarray) -> np.ndarray:
        x = build(z)
        fx, fy, fz, roll_m, pitch_m, yaw_m = gear_loads(x, u, a, e)
        c = frames.quaternion_to_dcm(x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3])
        g = navigator.gravity_mps2(int(e[E_EARTH]), lat, z[0])
        _, _, force_down = frames.body_to_ned(c, fx, fy, fz)
        moment_north, moment_east, _ = frames.body_to_ned(c, roll_m, pitch_m, yaw_m)
        residuals: np.ndarray = (
            np.array([force_down + a[A_MASS] * g, moment_north, moment_east]) / weight_n
        )
        return residuals

    wheels = aircraft.gear.wheels
    stiffness = sum(w.stiffness for w in wheels)
    z = np.array(
        [environment.ground_alt_m + min(w.z for w in wheels) - weight_n / stiffness, 0.0, 0.0]
    )
    for _ in range(REST_MAX_ITERATIONS):
        r = residual(z)
        if np.max(np.abs(r)) < REST_TOLERANCE:
            break
        jacobian = np.empty((3, 3))
        for j in range(3):
            dz = np.zeros(3)
            dz[j] = REST_FD_STEP
            jacobian[:, j] = (residual(z + dz) - r) / REST_FD_STEP
        try:
            z = z - np.linalg.solve(jacobian, r)
        except np.linalg.LinAlgError as error:
            raise RestingStateError(f"{aircraft.name}: no rest on the gear found") from error
    else:
        raise RestingStateError(f"{aircraft.name}: the rest on the gear did not converge")
    x = build(z)
    if np.any(wheel_normal_forces(x, u, a, e) <= 0.0):
        raise RestingStateError(f"{aircraft.name}: at rest a wheel carries no load")
    return State.from_array(x)
