"""Typed, frozen views of the state vector and the controls."""

import math
from array import array
from dataclasses import dataclass

import numpy as np

from sitl import frames
from sitl.frozen import direct_init
from sitl.model.layout import (
    N_CONTROLS,
    N_STATE,
    U_AILERON,
    U_BRAKE,
    U_ELEVATOR,
    U_RUDDER,
    U_THROTTLE,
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


@direct_init
@dataclass(frozen=True)
class Controls:
    """Normalised controls: surfaces in [-1, 1] (the book's signs), throttle, brake [0, 1]."""

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.0
    brake: float = 0.0  # wheel brakes [0, 1]

    def float32(self) -> "Controls":
        """The controls rounded to float32, as MAVLink and a tlog carry them."""
        # one array('f') round trip: cheaper than a numpy scalar per field, every step
        # (the fields named: astuple's deep copy costs more than the rest)
        return Controls(
            *array("f", (self.aileron, self.elevator, self.rudder, self.throttle, self.brake))
        )

    def to_array(self) -> np.ndarray:
        """The controls as a u vector (sitl.model.layout U_*)."""
        u = np.empty(N_CONTROLS)
        u[U_AILERON], u[U_ELEVATOR] = self.aileron, self.elevator
        u[U_RUDDER], u[U_THROTTLE] = self.rudder, self.throttle
        u[U_BRAKE] = self.brake
        return u


@dataclass(frozen=True)
class State:
    """The aircraft's state: body velocities and rates, attitude, position.

    Velocities are relative to the Earth in body FRD [m/s]; rates body FRD [rad/s];
    the attitude quaternion (w, x, y, z) rotates body into NED.
    """

    u_mps: float
    v_mps: float
    w_mps: float
    p_radps: float
    q_radps: float
    r_radps: float
    quaternion: tuple[float, float, float, float]
    north_m: float
    east_m: float
    lat_rad: float
    lon_rad: float
    alt_m: float
    prop_speed_radps: float = 0.0  # propeller shaft speed (propeller models)
    power_setting: float = 0.0  # engine power setting after the throttle lag [0, 1]

    @classmethod
    def from_array(cls, x: np.ndarray) -> "State":
        """The view of a state vector (sitl.model.layout X_*)."""
        return cls(
            u_mps=float(x[X_U]),
            v_mps=float(x[X_V]),
            w_mps=float(x[X_W]),
            p_radps=float(x[X_P]),
            q_radps=float(x[X_Q]),
            r_radps=float(x[X_R]),
            quaternion=(float(x[X_Q0]), float(x[X_Q1]), float(x[X_Q2]), float(x[X_Q3])),
            north_m=float(x[X_NORTH]),
            east_m=float(x[X_EAST]),
            lat_rad=float(x[X_LAT]),
            lon_rad=float(x[X_LON]),
            alt_m=float(x[X_ALT]),
            prop_speed_radps=float(x[X_PROP_SPEED]),
            power_setting=float(x[X_POWER_SETTING]),
        )

    @classmethod
    def level(
        cls,
        *,
        airspeed_mps: float,
        alt_m: float,
        lat_deg: float,
        lon_deg: float,
        heading_deg: float = 0.0,
        alpha_rad: float = 0.0,
        pitch_rad: float | None = None,
        roll_rad: float = 0.0,
    ) -> "State":
        """Wings-level flight (in still air) at an angle of attack; pitch defaults to alpha."""
        pitch = alpha_rad if pitch_rad is None else pitch_rad
        q = frames.euler_to_quaternion(roll_rad, pitch, math.radians(heading_deg))
        return cls(
            u_mps=airspeed_mps * math.cos(alpha_rad),
            v_mps=0.0,
            w_mps=airspeed_mps * math.sin(alpha_rad),
            p_radps=0.0,
            q_radps=0.0,
            r_radps=0.0,
            quaternion=q,
            north_m=0.0,
            east_m=0.0,
            lat_rad=math.radians(lat_deg),
            lon_rad=math.radians(lon_deg),
            alt_m=alt_m,
        )

    def to_array(self) -> np.ndarray:
        """The state vector (sitl.model.layout X_*)."""
        x = np.empty(N_STATE)
        x[X_U], x[X_V], x[X_W] = self.u_mps, self.v_mps, self.w_mps
        x[X_P], x[X_Q], x[X_R] = self.p_radps, self.q_radps, self.r_radps
        x[X_Q0 : X_Q3 + 1] = self.quaternion
        x[X_NORTH], x[X_EAST] = self.north_m, self.east_m
        x[X_LAT], x[X_LON], x[X_ALT] = self.lat_rad, self.lon_rad, self.alt_m
        x[X_PROP_SPEED], x[X_POWER_SETTING] = self.prop_speed_radps, self.power_setting
        return x

    @property
    def euler_rad(self) -> tuple[float, float, float]:
        """The book's (roll, pitch, heading) [rad], heading in [-pi, pi]."""
        return frames.quaternion_to_euler(*self.quaternion)

    @property
    def velocity_ned_mps(self) -> tuple[float, float, float]:
        """Velocity over the ground in NED [m/s] (body velocities through the DCM)."""
        c = frames.quaternion_to_dcm(*self.quaternion)
        return frames.body_to_ned(c, self.u_mps, self.v_mps, self.w_mps)
