"""The estimator: sensor readings in, an ``Estimate`` out.

The book's "inexpensive commercial autonomous control system" knows the aircraft only
through its sensors. ``Estimator.update(*readings)`` takes every reading as it arrives
(any sensor, any order, each stamped with its ``time_s``; a reading goes to its
handler by its type); ``estimate()`` gives the current ``Estimate``.

Each gyroscope sample is one kernel call (``_gyro_step``): the attitude filter's step
(``attitude.mahony_step``, with the GPS-compensated gravity of ``gps_gravity`` as its
reference when recent), the specific force rotated into NED appended to the force
history and, plus gravity, propagating the position filter (``position``). A GPS fix
(3D) corrects the horizontal channels and the vertical velocity, the barometric
altitude (ISA pressure altitude, referenced to the GPS altitude at the start and then
slowly to the GPS altitude while the fix lasts) the vertical position. The GPS latency
IS compensated: a fix of latency L is moved forward by L with its own velocity (and its
velocity by L with the estimated acceleration) before it is fused.

Without a 3D fix (fix_type < 3) the estimator dead-reckons: the accelerometer keeps
propagating, and the horizontal velocity is pulled toward air velocity (true
airspeed along the air velocity's direction in the body, learnt while the GPS was
there) plus the wind learnt likewise (``air_data``; a position reset when the fix
returns far from the dead-reckoned position); ``gps_ok`` is False until a fix returns.
Everything is deterministic: no clocks, no random draws; run as plain Python
(``NUMBA_DISABLE_JIT=1``) the kernels give the same bits (tests/sitl/sim/test_fast_paths.py).
"""

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sitl import frames
from sitl.autopilot.estimator.air_data import (
    air_data_step,
    air_velocity,
    airspeeds,
    pressure_altitude_m,
)
from sitl.autopilot.estimator.attitude import (
    MAHONY_ACCEL,
    MAHONY_GPS_GRAVITY,
    MAHONY_MAG,
    aligned_quaternion,
    mahony_gains,
    mahony_step,
)
from sitl.autopilot.estimator.config import (
    DECLINATION_CELL_M,
    GPS_ACCEL_MAX_AGE_S,
    MAX_IMU_STEP_S,
    MIN_DEAD_RECKONING_AIRSPEED_MPS,
    EstimatorConfig,
)
from sitl.autopilot.estimator.estimate import Estimate
from sitl.autopilot.estimator.geometry import ZERO, Quaternion, Vector, euler_wrapped
from sitl.autopilot.estimator.gps_gravity import GpsGravity, record_force
from sitl.autopilot.estimator.position import (
    NAV_ACCEL,
    NAV_DOWN,
    NAV_EAST,
    NAV_NORTH,
    NAV_SIZE,
    Axis,
    correct_baro,
    correct_gps,
    propagate,
)
from sitl.compile.jit import kernel
from sitl.constants import STANDARD_GRAVITY_MPS2, WGS84_SEMI_MAJOR_AXIS_M
from sitl.environment import magnetic
from sitl.geodesy import metres_per_radian, north_east_m, offset_geodetic
from sitl.model.navigator import EARTH_WGS84, gravity_mps2
from sitl.sensors import (
    AccelReading,
    AirspeedReading,
    BaroReading,
    GpsFixType,
    GpsReading,
    GyroReading,
    MagReading,
    Reading,
)

# A named tuple built from a tuple of all its fields, at half the cost of calling the class.
_new_tuple = tuple.__new__


class Estimator:
    """Attitude, position, velocity and airspeed from sensor readings (module docstring)."""

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        """An estimator that has seen nothing yet (identity attitude, no home)."""
        self.config = c = config or EstimatorConfig()
        self._decimal_year = magnetic.decimal_year(c.magnetic_date)
        self._q: Quaternion = (1.0, 0.0, 0.0, 0.0)
        self._aligned = c.initial_euler_rad is not None
        if c.initial_euler_rad is not None:
            self._q = frames.euler_to_quaternion(*c.initial_euler_rad)
        self._bias: Vector = (0.0, 0.0, 0.0)
        self._rates: Vector = (0.0, 0.0, 0.0)
        self._accel: Vector | None = None
        self._mag: Vector | None = None
        self._gyro_time: float | None = None
        self._time = 0.0
        self.home: tuple[float, float] | None = c.home_lat_lon_deg
        self._home_alt = 0.0
        self._radii_of: tuple[tuple[float, float], float] | None = None  # (home, alt)
        self._radii = (0.0, 0.0)  # metres_per_radian of it
        # roll, pitch, wrapped heading [rad] of the quaternion _euler_q (None: not known)
        self._euler: Vector = (0.0, 0.0, 0.0)
        self._euler_q: Quaternion | None = None
        self._nav = np.zeros(NAV_SIZE)  # the three axes and the acceleration (NAV_*)
        self._north = Axis(self._nav, NAV_NORTH, c.horizontal_time_constant_s)
        self._east = Axis(self._nav, NAV_EAST, c.horizontal_time_constant_s)
        self._down = Axis(self._nav, NAV_DOWN, c.vertical_time_constant_s)  # -altitude
        self._alt_initialised = False
        self._gps_ok = False
        self._last_gps_time: float | None = None
        self._last_baro_time: float | None = None
        self._baro_offset_m: float | None = None  # GPS altitude - pressure altitude
        self._baro: BaroReading | None = None
        self._declination_rad = 0.0
        self._declination_at: tuple[float, float] | None = None
        self._wind_ne: tuple[float, float] = (0.0, 0.0)
        # air velocity / true airspeed, body FRD: (1, 0, 0) until the GPS shows better
        self._air_direction_body: Vector = (1.0, 0.0, 0.0)
        self._tas = 0.0
        self._cas = 0.0
        self._gravity = STANDARD_GRAVITY_MPS2
        self._gps_gravity = GpsGravity(c)  # (its force history: the gyro step's)
        self._gains = mahony_gains(c)

    # -- readings ---------------------------------------------------------------------

    def update(self, *readings: Reading) -> None:
        """Take readings (any sensors, in their order), each stamped ``time_s`` [s]."""
        handlers = _HANDLERS
        for reading in readings:
            time_s = reading.time_s
            if time_s > self._time:  # max(self._time, time_s)
                self._time = time_s
            kind = type(reading)
            handler = handlers.get(kind)
            if handler is None:
                handler = _handler_for(kind)
            if handler is not None:
                handler(self, reading)

    def _on_accel(self, reading: AccelReading) -> None:
        self._accel = reading.specific_force_body_mps2
        if not self._aligned and self._mag is not None:
            self._align()

    def _on_mag(self, reading: MagReading) -> None:
        self._mag = reading.field_body_gauss
        if not self._aligned and self._accel is not None:
            self._align()

    def _align(self) -> None:
        """Coarse alignment from the latest accelerometer and magnetometer samples."""
        assert self._accel is not None and self._mag is not None
        self._q = aligned_quaternion(self._accel, self._mag, self._declination_rad)
        self._aligned = True

    def _on_gyro(self, reading: GyroReading) -> None:
        """Mahony step and inertial propagation over the time since the last gyro sample.

        The propagation (in ``_gyro_step``): the specific force in NED [m/s^2] plus
        gravity into each axis, its running integral kept for the GPS gravity; then
        dead reckoning on air velocity without GPS.
        """
        time_s = reading.time_s
        last, self._gyro_time = self._gyro_time, time_s
        gyro = reading.angular_rate_body_radps
        dt = time_s - last if last is not None else 0.0
        if not 0.0 < dt <= MAX_IMU_STEP_S:  # the first sample, or a restart
            bias = self._bias
            self._rates = (gyro[0] - bias[0], gyro[1] - bias[1], gyro[2] - bias[2])
            return
        gps_gravity = self._gps_gravity
        accel, mag, gravity = self._accel, self._mag, gps_gravity.gravity_ned
        inputs = 0
        if accel is not None:
            inputs |= MAHONY_ACCEL
        else:
            accel = ZERO
        if mag is not None:
            inputs |= MAHONY_MAG
        else:
            mag = ZERO
        if gravity is not None and time_s - gps_gravity.time_s <= GPS_ACCEL_MAX_AGE_S:
            inputs |= MAHONY_GPS_GRAVITY
        else:
            gravity = ZERO
        history = gps_gravity.history
        q, self._bias, self._rates, self._euler, room = _gyro_step(
            self._q,
            self._bias,
            gyro,
            accel,
            mag,
            gravity,
            inputs,
            self._gravity,
            self._declination_rad,
            self._gains,
            dt,
            time_s,
            self._nav,
            history.rows,
            history.span,
        )
        self._q = self._euler_q = q
        if room == 0:
            history.grow()
        if (
            inputs & MAHONY_ACCEL
            and not self._gps_ok
            and self.home is not None
            and self._tas > MIN_DEAD_RECKONING_AIRSPEED_MPS
        ):
            self._dead_reckon(q, dt)

    def _dead_reckon(self, q: Quaternion, dt: float) -> None:
        """Pull the horizontal velocity toward air velocity + wind (no GPS) over dt [s]."""
        air_n, air_e = air_velocity(q, self._air_direction_body, self._tas)
        gain = min(dt / self.config.dead_reckoning_time_constant_s, 1.0)
        self._north.velocity += gain * (air_n + self._wind_ne[0] - self._north.velocity)
        self._east.velocity += gain * (air_e + self._wind_ne[1] - self._east.velocity)

    @property
    def _accel_ned(self) -> Vector:
        """The latest acceleration estimate, NED [m/s^2]."""
        nav = self._nav
        return (nav.item(NAV_ACCEL), nav.item(NAV_ACCEL + 1), nav.item(NAV_ACCEL + 2))

    def _learn_air_data(self, velocity_ned: Vector, dt: float) -> None:
        """Wind (NE, slow) and the air velocity's direction in the body (fast), low-passed.

        A body-fixed error (sideslip, heading error) turns with the aircraft and is
        taken by the fast body term; a constant wind stays when the aircraft turns and
        ends in the slow NE term.
        """
        c = self.config
        self._wind_ne, self._air_direction_body = air_data_step(
            self._q,
            self._air_direction_body,
            self._tas,
            self._wind_ne,
            velocity_ned,
            min(dt / c.wind_time_constant_s, 1.0),
            min(dt / c.air_direction_time_constant_s, 1.0),
        )

    def _on_baro(self, reading: BaroReading) -> None:
        """Pressure altitude, referenced to the GPS, corrects the vertical channel."""
        self._baro = reading
        last, self._last_baro_time = self._last_baro_time, reading.time_s
        if self._baro_offset_m is None:
            return  # no GPS reference yet
        if not self._alt_initialised:
            altitude = pressure_altitude_m(reading.pressure_pa) + self._baro_offset_m
            self._down.position = -altitude
            self._alt_initialised = True
            return
        dt = reading.time_s - last if last is not None else 0.0
        if dt > 0.0:
            down = self._down
            correct_baro(
                self._nav, reading.pressure_pa, self._baro_offset_m, dt, down.k1, down.k2, down.k3
            )

    def _on_airspeed(self, reading: AirspeedReading) -> None:
        """Calibrated airspeed, then true airspeed in the barometer's air."""
        baro = self._baro
        if baro is not None:
            self._cas, self._tas = airspeeds(
                reading.differential_pressure_pa, True, baro.temperature_k, baro.pressure_pa
            )
        else:
            self._cas, self._tas = airspeeds(reading.differential_pressure_pa, False, 0.0, 0.0)

    def _on_gps(self, reading: GpsReading) -> None:
        """A 3D fix, moved forward by the latency, corrects the horizontal channels."""
        c = self.config
        if reading.fix_type < GpsFixType.FIX_3D:
            self._gps_ok = False
            self._gps_gravity.clear()
            return
        latency = c.gps_latency_s
        vn, ve, vd = reading.velocity_ned_mps
        first = self._last_gps_time is None
        if self.home is None:
            self.home = (reading.lat_deg, reading.lon_deg)
        if first:
            self._home_alt = reading.alt_msl_m
        self._update_position_models(reading.lat_deg, reading.lon_deg, reading.alt_msl_m)
        if first and self.config.initial_euler_rad is None and self._aligned:
            self._align()  # again, now that the declination is known
        home = self.home
        north, east = north_east_m(
            reading.lat_deg, reading.lon_deg, home[0], home[1], self._home_alt
        )
        north, east = north + vn * latency, east + ve * latency
        altitude = reading.alt_msl_m - vd * latency
        last, self._last_gps_time = self._last_gps_time, reading.time_s
        # dt 0: the first fix, or the first after a loss, only (re)starts the channels
        dt = reading.time_s - last if self._gps_ok and last is not None else 0.0
        jump = math.hypot(north - self._north.position, east - self._east.position)
        if last is None or (not self._gps_ok and jump > c.gps_reset_distance_m):
            # start at the fix (after dead reckoning: reset, as EKF2 does on GPS regain)
            self._north.position, self._east.position = north, east
            self._north.velocity, self._east.velocity = vn, ve
            if last is None:
                self._down.velocity = vd
        self._gps_ok = True
        self._gps_gravity.update(reading.time_s, reading.velocity_ned_mps)
        if dt > 0.0:  # position, then the fix's velocity moved forward by the latency
            n_axis, e_axis = self._north, self._east
            correct_gps(
                self._nav,
                north,
                east,
                vn,
                ve,
                vd,
                latency,
                dt,
                c.gps_velocity_gain_per_s * dt,
                (n_axis.k1, n_axis.k2, n_axis.k3),
                (e_axis.k1, e_axis.k2, e_axis.k3),
            )
        # the baro's reference to the GPS altitude, slowly (the baro's drift)
        if self._baro is not None:
            offset = altitude - pressure_altitude_m(self._baro.pressure_pa)
            if self._baro_offset_m is None:
                self._baro_offset_m = offset
            elif dt > 0.0:
                gain = min(dt / c.baro_reference_time_constant_s, 1.0)
                self._baro_offset_m += gain * (offset - self._baro_offset_m)
        # wind: ground velocity minus air velocity, learnt while the fix lasts
        if self._tas > MIN_DEAD_RECKONING_AIRSPEED_MPS and dt > 0.0:
            an, ae, ad = self._accel_ned
            self._learn_air_data((vn + an * latency, ve + ae * latency, vd + ad * latency), dt)

    def _update_position_models(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        """Gravity and the WMM declination at the position (the WMM again every ~10 km)."""
        self._gravity = gravity_mps2(EARTH_WGS84, math.radians(lat_deg), alt_m)
        here = (lat_deg, lon_deg)
        if self._declination_at is not None:
            dlat = math.radians(lat_deg - self._declination_at[0]) * WGS84_SEMI_MAJOR_AXIS_M
            dlon = math.radians(lon_deg - self._declination_at[1]) * WGS84_SEMI_MAJOR_AXIS_M
            if math.hypot(dlat, dlon * math.cos(math.radians(lat_deg))) < DECLINATION_CELL_M:
                return
        declination = magnetic.declination_deg(lat_deg, lon_deg, alt_m, self._decimal_year)
        self._declination_rad = math.radians(declination)
        self._declination_at = here

    # -- output -----------------------------------------------------------------------

    def estimate(self) -> Estimate:
        """The current estimate (time of the latest reading)."""
        q = self._q
        if self._euler_q is not q:  # (the gyro step gives them with each new attitude)
            self._euler, self._euler_q = euler_wrapped(*q), q
        roll, pitch, heading = self._euler
        nav = self._nav.tolist()
        north, east = nav[NAV_NORTH], nav[NAV_EAST]
        home = self.home
        if home is not None:
            # (the home's metres per radian, kept: the GPS's ned_offset_to_geodetic)
            radii_of = self._radii_of
            if radii_of is None or radii_of[0] is not home or radii_of[1] != self._home_alt:
                self._radii_of = (home, self._home_alt)
                self._radii = metres_per_radian(home[0], self._home_alt)
            lat, lon = offset_geodetic(home[0], home[1], *self._radii, north, east)
        else:
            lat, lon = 0.0, 0.0
        return _new_tuple(  # Estimate(...) without the named tuple's Python-level __new__
            Estimate,
            (
                self._time,
                q,
                roll,
                pitch,
                heading,
                self._rates,
                lat,
                lon,
                -nav[NAV_DOWN],
                north,
                east,
                (nav[NAV_NORTH + 1], nav[NAV_EAST + 1], nav[NAV_DOWN + 1]),
                self._tas,
                self._cas,
                self._gps_ok,
            ),
        )


# The reading types and their handlers, in the order the types are tried for a subclass.
_HANDLERS: dict[type, Callable[[Estimator, Any], None] | None] = {
    GyroReading: Estimator._on_gyro,
    AccelReading: Estimator._on_accel,
    MagReading: Estimator._on_mag,
    BaroReading: Estimator._on_baro,
    AirspeedReading: Estimator._on_airspeed,
    GpsReading: Estimator._on_gps,
}


def _handler_for(kind: type) -> Callable[[Estimator, Any], None] | None:
    """The handler of a reading type not in _HANDLERS (a subclass; None: ignored), kept."""
    handler = next((h for base, h in _HANDLERS.items() if issubclass(kind, base)), None)
    _HANDLERS[kind] = handler
    return handler


@kernel
def _gyro_step(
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
    time_s: float,
    nav: np.ndarray,
    rows: np.ndarray,
    span: np.ndarray,
) -> tuple[Quaternion, Vector, Vector, Vector, int]:
    """The estimator's gyro step at ``time_s`` [s]: one kernel call.

    ``mahony_step``; with an accelerometer sample the specific force rotated into NED
    [m/s^2] appended to the force history (``record_force``: rows, span) and, plus
    gravity [m/s^2], propagating the three axes of ``nav`` (``propagate``, in place).
    Returns (q, gyro bias [rad/s], rates [rad/s], (roll, pitch, heading wrapped)
    [rad] of q, rows still free in the history).
    """
    q, bias, rates, f_ned = mahony_step(
        q, bias, gyro, accel, mag, gps_gravity_ned, inputs, gravity, declination_rad, gains, dt
    )
    # (full: the caller grows the rows when none are left, so this is a guard only)
    if inputs & MAHONY_ACCEL and span[1] - span[0] < rows.shape[0]:
        record_force(rows, span, time_s, f_ned, dt)
        propagate(nav, f_ned, gravity, dt)
    room = rows.shape[0] - (span[1] - span[0])
    return q, bias, rates, euler_wrapped(q[0], q[1], q[2], q[3]), room
