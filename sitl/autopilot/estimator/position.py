"""The position and velocity filter: a third-order complementary filter per NED axis.

Position, velocity and an acceleration-bias state per axis (the filter of ArduPilot's
AP_InertialNav, gains k1 = 3/tau, k2 = 3/tau^2, k3 = 1/tau^3), propagated by the
accelerometer rotated into NED plus gravity (``propagate``), corrected by the GPS
position and velocity (``correct_gps``) and, vertically, by the barometric altitude
(``correct_baro``). The three axes and the latest acceleration live in one array (the
NAV_* slots) that the kernels change in place and ``Axis`` views.
"""

import numpy as np

from sitl.autopilot.estimator.air_data import pressure_altitude_m
from sitl.autopilot.estimator.geometry import Vector
from sitl.compile.jit import kernel

# Slots of the position filter's array: per axis (north, east, down) position [m],
# velocity [m/s] and acceleration bias [m/s^2], then the latest acceleration, NED [m/s^2].
NAV_NORTH, NAV_EAST, NAV_DOWN = 0, 3, 6  # each axis: + 0 position, + 1 velocity, + 2 bias
NAV_ACCEL = 9  # .. 11: north, east, down
NAV_SIZE = 12


class Axis:
    """Third-order complementary filter of one axis: a view of its three NAV_* slots.

    Position [m] and velocity [m/s] (the acceleration bias [m/s^2] follows them),
    and the gains k1 = 3/tau, k2 = 3/tau^2, k3 = 1/tau^3 of the axis's time constant
    tau [s] that ``correct_position`` is given.
    """

    __slots__ = ("_i", "_nav", "k1", "k2", "k3")

    def __init__(self, nav: np.ndarray, index: int, time_constant_s: float) -> None:
        """The axis at ``nav[index:index + 3]`` with time constant tau [s]."""
        self._nav = nav
        self._i = index
        self.k1 = 3.0 / time_constant_s
        self.k2 = 3.0 / time_constant_s**2
        self.k3 = 1.0 / time_constant_s**3

    @property
    def position(self) -> float:
        """Position [m] along the axis."""
        position_m: float = self._nav.item(self._i)
        return position_m

    @position.setter
    def position(self, value: float) -> None:
        self._nav[self._i] = value

    @property
    def velocity(self) -> float:
        """Velocity [m/s] along the axis."""
        velocity_mps: float = self._nav.item(self._i + 1)
        return velocity_mps

    @velocity.setter
    def velocity(self, value: float) -> None:
        self._nav[self._i + 1] = value


@kernel
def propagate(nav: np.ndarray, f_ned: Vector, gravity: float, dt: float) -> None:
    """The three axes of ``nav`` advanced over dt [s] by the specific force [m/s^2, NED].

    Acceleration per axis: the force (plus gravity [m/s^2] down) plus the axis's
    bias; position += (velocity + a dt / 2) dt, velocity += a dt; the accelerations
    kept in NAV_ACCEL.
    """
    fn, fe, fd = f_ned
    for axis, force in ((NAV_NORTH, fn), (NAV_EAST, fe), (NAV_DOWN, fd + gravity)):
        acceleration = force + nav[axis + 2]
        nav[axis] += (nav[axis + 1] + 0.5 * acceleration * dt) * dt
        nav[axis + 1] += acceleration * dt
        nav[NAV_ACCEL + axis // 3] = acceleration


@kernel
def correct_position(
    nav: np.ndarray, i: int, measured: float, dt: float, k1: float, k2: float, k3: float
) -> None:
    """The axis at ``nav[i:i + 3]`` corrected by a position fix [m] dt [s] after the last."""
    position, velocity, bias = nav[i], nav[i + 1], nav[i + 2]
    error = measured - position
    # gains times dt beyond 1 would overshoot: cap (a long gap since the last fix)
    gain = k1 * dt
    if gain > 1.0:  # min(k1 dt, 1), written out (Python's min, to the bit)
        gain = 1.0
    nav[i] = position + gain * error
    nav[i + 1] = velocity + k2 * dt * error
    nav[i + 2] = bias + k3 * dt * error


@kernel
def correct_velocity(nav: np.ndarray, i: int, measured: float, gain_dt: float) -> None:
    """The axis at ``nav[i:i + 3]`` pulled toward a velocity fix [m/s] by gain * dt."""
    velocity = nav[i + 1]
    if gain_dt > 1.0:  # min(gain_dt, 1)
        gain_dt = 1.0
    nav[i + 1] = velocity + gain_dt * (measured - velocity)


@kernel
def correct_gps(
    nav: np.ndarray,
    north: float,
    east: float,
    vn: float,
    ve: float,
    vd: float,
    latency: float,
    dt: float,
    gain_dt: float,
    north_gains: Vector,
    east_gains: Vector,
) -> None:
    """A GPS fix's corrections of ``nav``: position [m] north and east, then velocity [m/s].

    ``correct_position`` of the north and east axes (their k1, k2, k3) dt [s] after
    the last fix, then ``correct_velocity`` of the three axes by ``gain_dt`` toward
    the fix's velocity moved forward by ``latency`` [s] with the estimated
    acceleration (the latest, NAV_ACCEL).
    """
    correct_position(nav, NAV_NORTH, north, dt, north_gains[0], north_gains[1], north_gains[2])
    correct_position(nav, NAV_EAST, east, dt, east_gains[0], east_gains[1], east_gains[2])
    an, ae, ad = nav[NAV_ACCEL], nav[NAV_ACCEL + 1], nav[NAV_ACCEL + 2]
    correct_velocity(nav, NAV_NORTH, vn + an * latency, gain_dt)
    correct_velocity(nav, NAV_EAST, ve + ae * latency, gain_dt)
    correct_velocity(nav, NAV_DOWN, vd + ad * latency, gain_dt)


@kernel
def correct_baro(
    nav: np.ndarray,
    pressure_pa: float,
    offset_m: float,
    dt: float,
    k1: float,
    k2: float,
    k3: float,
) -> None:
    """The down axis of ``nav`` corrected by a barometer reading dt [s] after the last.

    The altitude: the pressure altitude of ``pressure_pa`` [Pa] plus the GPS
    reference ``offset_m`` [m]; ``correct_position`` with the down axis's gains.
    """
    altitude = pressure_altitude_m(pressure_pa) + offset_m
    correct_position(nav, NAV_DOWN, -altitude, dt, k1, k2, k3)
