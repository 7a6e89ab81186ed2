"""The built-in autopilot's state estimator: sensor readings in, an ``Estimate`` out.

The book's "inexpensive commercial autonomous control system" knows the aircraft only
through its sensors. ``Estimator.update(reading)`` takes every reading as it arrives
(any sensor, any order, each stamped with its ``time_s``); ``estimate()`` gives the
current ``Estimate``. ``Estimate.from_truth`` builds the same type from ground truth,
so the autopilot can also fly on the truth (``--truth``).

Attitude: a Mahony complementary filter (Mahony, Hamel & Pflimlin, "Nonlinear
complementary filters on the special orthogonal group", IEEE TAC 53(5), 2008) on the
gyroscope, with a proportional and an integral (gyro bias) correction from

- gravity, from the accelerometer *compensated by the GPS acceleration* (the
  method of ArduPilot's AP_AHRS_DCM, "drift correction"): over a sliding window of
  the last fixes, the change of GPS velocity minus the integral of the specific
  force rotated into NED (both on the GPS's delayed time line) is gravity, whatever
  the aircraft does; in a steady 30 deg turn this removes the 0.58 g centripetal
  acceleration that would otherwise tilt the vertical by the bank. (Compensating
  with omega x v from the gyro instead couples the yaw-bias estimate into roll by
  V/g = 5 s and, through the magnetometer's dip, made the loop unstable.) Without a
  recent fix the raw accelerometer serves, but only within a few per cent of 1 g
  (straight flight); in turns the attitude then coasts on the bias-corrected gyro.
- the magnetometer, for heading only: the body field is levelled with the estimated
  attitude and compared with the WMM2025 field's horizontal direction at the
  position (the declination), so the output heading is TRUE heading; the correction
  acts about NED down alone and cannot disturb roll and pitch.

Position and velocity: one third-order complementary filter per NED axis (position,
velocity and an acceleration-bias state; the filter of ArduPilot's AP_InertialNav,
gains k1 = 3/tau, k2 = 3/tau^2, k3 = 1/tau^3), propagated by the accelerometer
rotated into NED plus gravity. Horizontal: corrected by the GPS position (and, with
its own gain, the GPS velocity). Vertical: corrected by the barometric altitude (ISA
pressure altitude, referenced to the GPS altitude at the start and then slowly to the
GPS altitude while the fix lasts) and the GPS vertical velocity. The GPS latency IS
compensated: a fix of latency L is moved forward by L with its own velocity (and its
velocity by L with the estimated acceleration) before it is fused.

Without a 3D fix (fix_type < 3) the estimator dead-reckons: the accelerometer keeps
propagating, and the horizontal velocity is pulled toward air velocity (true
airspeed along the air velocity's direction in the body, learnt while the GPS was
there) plus the wind learnt likewise (a position reset when the fix returns far from
the dead-reckoned position);
``gps_ok`` is False until a fix returns. Airspeed: calibrated airspeed from the
differential pressure, true airspeed with the barometer's pressure and temperature.
Everything is deterministic: no clocks, no random draws. The attitude step at the IMU
rate is one compiled kernel (``mahony_step``, sitl.compile.jit, called with the Euler angles of
the new attitude in one ``_gyro_step``); run as plain Python (``NUMBA_DISABLE_JIT=1``)
it gives the same bits (tests/test_fast_paths.py). The whole gyro step is that one
kernel call: ``_gyro_step`` also propagates the three position axes (held in one
array, ``NAV_*`` slots, which ``_Axis`` views) and appends to the specific-force
integral (an array of rows, ``_ForceHistory``), with the arithmetic of the Python
``_Axis.propagate`` expression for expression; a reading goes to its handler by its
type in one dict look-up.
"""

import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from datetime import date
from typing import Any, NamedTuple

import numpy as np

from sitl import frames
from sitl.compile.jit import kernel
from sitl.constants import (
    ISA_EARTH_RADIUS_M,
    ISA_GAS_CONSTANT_JPKGK,
    ISA_SEA_LEVEL_PRESSURE_PA,
    ISA_SEA_LEVEL_TEMPERATURE_K,
    ISA_TROPOSPHERE_LAPSE_KPM,
    STANDARD_GRAVITY_MPS2,
    WGS84_SEMI_MAJOR_AXIS_M,
)
from sitl.environment import atmosphere, magnetic
from sitl.geodesy import metres_per_radian, north_east_m, offset_geodetic
from sitl.model.navigator import EARTH_WGS84, gravity_mps2
from sitl.model.truth import Truth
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
from sitl.sensors.gps import GPS_HORIZONTAL_SIGMA_M, GPS_LATENCY_S
from sitl.sensors.magnetometer import MAG_DEFAULT_DATE

Vector = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]

# Mahony gains. A second-order loop with kp = 2 zeta wn and ki = wn^2: wn = 0.3 rad/s,
# zeta = 1.7 settles a tilt error in ~1 s (kp) and a 0.5 deg/s turn-on gyro bias
# (GYRO_TURN_ON_BIAS_SIGMA_RADPS) in ~15 s, slow enough to average accelerometer gusts.
ATTITUDE_KP_PER_S = 1.0
ATTITUDE_KI_PER_S2 = 0.09
HEADING_KP_PER_S = 0.5  # the magnetometer: noisier in direction than the gravity vector
# ... and this fraction of it in a turn (the specific force beyond the raw gravity gate
# of 1 g). The field is levelled with the estimated tilt, and in a turn the tilt comes
# from the GPS gravity, whose NED force integral is rotated by the estimated heading:
# heading error -> tilt error (by the centripetal acceleration / g) -> heading error
# (by tan(dip), ~1.9 at Albuquerque). At the c172's 40 deg bank limit this loop
# diverged (9 deg pitch and 11 deg heading error after 10 s of turn at full gain); in
# the turn the heading coasts on the bias-corrected gyro instead.
TURN_HEADING_GAIN_FRACTION = 0.1
# The bias is learnt only below this spin rate [rad/s] (PX4 attitude_estimator_q:
# spinRate < 0.175 rad/s) and within RAW_GRAVITY_GATE_FRACTION of 1 g.
BIAS_LEARNING_MAX_RATE_RADPS = 0.175
# ... and only once aligned: the references' error (the sine of the angle) below this,
# so that a startup from a wrong attitude does not wind the integrator up.
BIAS_LEARNING_MAX_ERROR = math.sin(math.radians(5.0))
# Use a GPS-compensated gravity sample only within this fraction of g of 1 g (PX4's
# attitude_estimator_q ignores the accelerometer outside 0.5-1.5 g in the same way).
GRAVITY_GATE_FRACTION = 0.25
# Without GPS compensation: the raw specific force only within this fraction of 1 g;
# a 15 deg bank pulls 1/cos(15 deg) = 1.035 g, so a 3 % gate takes straight flight only.
RAW_GRAVITY_GATE_FRACTION = 0.03
# Window [s] over which the GPS velocity is differenced: 5 fixes at 10 Hz take the
# 0.05 m/s velocity noise (GPS_HORIZONTAL_VELOCITY_SIGMA_MPS) to ~0.14 m/s^2 (0.8 deg).
GPS_ACCEL_WINDOW_S = 0.5
# A GPS gravity sample older than this [s] is not used (the fix is lost).
GPS_ACCEL_MAX_AGE_S = 0.5
# Clamp of the bias estimate [rad/s]: ten turn-on sigmas of the simulated gyro.
GYRO_BIAS_LIMIT_RADPS = math.radians(5.0)

# Complementary position filter time constants [s] (AP_InertialNav's defaults are
# 1-2 s horizontal, 5 s vertical: INAV_TC_XY, INAV_TC_Z).
HORIZONTAL_TIME_CONSTANT_S = 2.0
VERTICAL_TIME_CONSTANT_S = 3.0
GPS_VELOCITY_GAIN_PER_S = 2.0  # pull toward the GPS velocity (0.05 m/s accurate)
# Baro-to-GPS altitude reference: slow, so that the baro carries the short term and
# the GPS the long term (baro drift of ~0.7 m over minutes, BARO_DRIFT_CORRELATION_TIME_S).
BARO_REFERENCE_TIME_CONSTANT_S = 60.0
# Dead reckoning: time constant [s] of the pull to air velocity + wind without GPS.
DEAD_RECKONING_TIME_CONSTANT_S = 2.0
# Wind learning while the GPS is there: time constant [s] of its low-pass filter.
WIND_TIME_CONSTANT_S = 20.0
# A fix this far [m] from the dead-reckoned position, when the GPS returns, resets the
# position to it (ten times the receiver's per-axis sigma, GPS_HORIZONTAL_SIGMA_M).
GPS_RESET_DISTANCE_M = 10.0 * GPS_HORIZONTAL_SIGMA_M
# How long [s] the specific-force integral is kept: window + latency, with margin.
FORCE_HISTORY_S = 2.0
# Learning of the air velocity's direction in the body [s]: faster than the wind, to
# follow the angle of attack of a turn's load and tell body-fixed errors from wind.
AIR_DIRECTION_TIME_CONSTANT_S = 5.0
# Longest gap between IMU samples [s] that is integrated (longer: a restart).
MAX_IMU_STEP_S = 0.1
# Below this airspeed [m/s] no air-velocity dead reckoning (on the ground).
MIN_DEAD_RECKONING_AIRSPEED_MPS = 10.0


@dataclass(frozen=True)
class EstimatorConfig:
    """Gains [1/s, 1/s^2], time constants [s], GPS latency [s] and magnetic date."""

    attitude_kp_per_s: float = ATTITUDE_KP_PER_S
    attitude_ki_per_s2: float = ATTITUDE_KI_PER_S2
    heading_kp_per_s: float = HEADING_KP_PER_S
    turn_heading_gain_fraction: float = TURN_HEADING_GAIN_FRACTION
    gravity_gate_fraction: float = GRAVITY_GATE_FRACTION
    gyro_bias_limit_radps: float = GYRO_BIAS_LIMIT_RADPS
    bias_learning_max_rate_radps: float = BIAS_LEARNING_MAX_RATE_RADPS
    bias_learning_max_error: float = BIAS_LEARNING_MAX_ERROR
    raw_gravity_gate_fraction: float = RAW_GRAVITY_GATE_FRACTION
    gps_acceleration_compensation: bool = True
    gps_acceleration_window_s: float = GPS_ACCEL_WINDOW_S
    horizontal_time_constant_s: float = HORIZONTAL_TIME_CONSTANT_S
    vertical_time_constant_s: float = VERTICAL_TIME_CONSTANT_S
    gps_velocity_gain_per_s: float = GPS_VELOCITY_GAIN_PER_S
    baro_reference_time_constant_s: float = BARO_REFERENCE_TIME_CONSTANT_S
    dead_reckoning_time_constant_s: float = DEAD_RECKONING_TIME_CONSTANT_S
    wind_time_constant_s: float = WIND_TIME_CONSTANT_S
    air_direction_time_constant_s: float = AIR_DIRECTION_TIME_CONSTANT_S
    gps_latency_s: float = GPS_LATENCY_S  # 0: not compensated
    gps_reset_distance_m: float = GPS_RESET_DISTANCE_M
    magnetic_date: date = MAG_DEFAULT_DATE
    # Starting attitude (roll, pitch, true heading) [rad]; None: aligned from the first
    # accelerometer and magnetometer samples.
    initial_euler_rad: Vector | None = None
    # Origin of north/east [deg]; None: the first GPS fix.
    home_lat_lon_deg: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        """Refuse non-positive time constants and negative gains."""
        for name in (
            "horizontal_time_constant_s",
            "vertical_time_constant_s",
            "baro_reference_time_constant_s",
            "dead_reckoning_time_constant_s",
            "wind_time_constant_s",
            "air_direction_time_constant_s",
            "gps_acceleration_window_s",  # (a window of 0 s divided by zero at the first fix)
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("attitude_kp_per_s", "attitude_ki_per_s2", "heading_kp_per_s"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.gps_latency_s >= 0.0:
            raise ValueError(f"gps_latency_s must be >= 0, got {self.gps_latency_s!r}")


class Estimate(NamedTuple):
    """The estimated state at ``time_s`` [s].

    quaternion: body FRD -> NED (w, x, y, z); roll, pitch, heading [rad] (the book's
    Euler angles, heading TRUE, in [-pi, pi)); body rates FRD [rad/s]; geodetic
    lat/lon [deg]; altitude MSL [m]; north/east of the home [m]; velocity over the
    ground NED [m/s]; true and calibrated airspeed [m/s]; gps_ok: a 3D fix is in use.
    Immutable (a named tuple: built every step, three times cheaper than a frozen
    dataclass); a changed copy is ``estimate._replace(field=value)``.
    """

    time_s: float
    quaternion: Quaternion
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    rates_body_radps: Vector
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    north_m: float
    east_m: float
    velocity_ned_mps: Vector
    airspeed_mps: float
    calibrated_airspeed_mps: float
    gps_ok: bool

    @classmethod
    def from_truth(
        cls, truth: Truth, home_lat_lon_deg: tuple[float, float] | None = None
    ) -> "Estimate":
        """The ground truth as an Estimate; north/east from ``home`` (default: here)."""
        return cls.exact(
            time_s=truth.time_s,
            quaternion=truth.quaternion,
            rates_body_radps=truth.angular_rate_body_radps,
            lat_deg=truth.lat_deg,
            lon_deg=truth.lon_deg,
            alt_msl_m=truth.alt_msl_m,
            velocity_ned_mps=truth.velocity_ned_mps,
            airspeed_mps=truth.true_airspeed_mps,
            calibrated_airspeed_mps=atmosphere.calibrated_airspeed_mps(truth.impact_pressure_pa),
            home_lat_lon_deg=home_lat_lon_deg,
        )

    @classmethod
    def exact(
        cls,
        *,
        time_s: float,
        quaternion: tuple[float, float, float, float],
        rates_body_radps: tuple[float, float, float],
        lat_deg: float,
        lon_deg: float,
        alt_msl_m: float,
        velocity_ned_mps: tuple[float, float, float],
        airspeed_mps: float,
        calibrated_airspeed_mps: float,
        home_lat_lon_deg: tuple[float, float] | None = None,
    ) -> "Estimate":
        """A known state as an Estimate (body -> NED quaternion w x y z, SI units)."""
        home = home_lat_lon_deg or (lat_deg, lon_deg)
        roll, pitch, heading = _euler_wrapped(*quaternion)  # (heading in [-pi, pi))
        north, east = north_east_m(lat_deg, lon_deg, home[0], home[1], alt_msl_m)
        return cls(
            time_s=time_s,
            quaternion=quaternion,
            roll_rad=roll,
            pitch_rad=pitch,
            heading_rad=heading,
            rates_body_radps=rates_body_radps,
            lat_deg=lat_deg,
            lon_deg=lon_deg,
            alt_msl_m=alt_msl_m,
            north_m=north,
            east_m=east,
            velocity_ned_mps=velocity_ned_mps,
            airspeed_mps=airspeed_mps,
            calibrated_airspeed_mps=calibrated_airspeed_mps,
            gps_ok=True,
        )


def pressure_altitude_m(pressure_pa: float) -> float:
    """ISA 1976 geometric pressure altitude [m] of a static pressure [Pa] (troposphere)."""
    exponent = -ISA_GAS_CONSTANT_JPKGK * ISA_TROPOSPHERE_LAPSE_KPM / STANDARD_GRAVITY_MPS2
    geopotential = (
        ISA_SEA_LEVEL_TEMPERATURE_K
        / ISA_TROPOSPHERE_LAPSE_KPM
        * ((pressure_pa / ISA_SEA_LEVEL_PRESSURE_PA) ** exponent - 1.0)
    )
    return ISA_EARTH_RADIUS_M * geopotential / (ISA_EARTH_RADIUS_M - geopotential)


# (the same arithmetic compiled, for the barometer handler's kernel)
_pressure_altitude_m = kernel(pressure_altitude_m)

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
_ZERO: Vector = (0.0, 0.0, 0.0)
# A named tuple built from a tuple of all its fields, at half the cost of calling the class.
_new_tuple = tuple.__new__


@kernel
def _cross(a: Vector, b: Vector) -> Vector:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def _norm(a: Vector) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@kernel
def _rotate(dcm: tuple[float, ...], v: Vector) -> Vector:
    """C v: body -> NED with the body -> NED matrix."""
    return (
        dcm[0] * v[0] + dcm[1] * v[1] + dcm[2] * v[2],
        dcm[3] * v[0] + dcm[4] * v[1] + dcm[5] * v[2],
        dcm[6] * v[0] + dcm[7] * v[1] + dcm[8] * v[2],
    )


@kernel
def _rotate_back(dcm: tuple[float, ...], v: Vector) -> Vector:
    """C^T v: NED -> body."""
    return (
        dcm[0] * v[0] + dcm[3] * v[1] + dcm[6] * v[2],
        dcm[1] * v[0] + dcm[4] * v[1] + dcm[7] * v[2],
        dcm[2] * v[0] + dcm[5] * v[1] + dcm[8] * v[2],
    )


# Slots of the position filter's array: per axis (north, east, down) position [m],
# velocity [m/s] and acceleration bias [m/s^2], then the latest acceleration, NED [m/s^2].
NAV_NORTH, NAV_EAST, NAV_DOWN = 0, 3, 6  # each axis: + 0 position, + 1 velocity, + 2 bias
NAV_ACCEL = 9  # .. 11: north, east, down
NAV_SIZE = 12
# Rows the specific-force history starts with (2 s at 250 Hz take ~500); it grows.
FORCE_HISTORY_ROWS = 1024


class _Axis:
    """Third-order complementary filter of one axis: a view of its three NAV_* slots.

    Position [m], velocity [m/s] and acceleration bias [m/s^2], propagated by an
    acceleration [m/s^2] (``propagate``; the gyro step's kernel does the same inline)
    and corrected by position and velocity fixes.
    """

    __slots__ = ("_i", "_nav", "k1", "k2", "k3")

    def __init__(self, nav: np.ndarray, index: int, time_constant_s: float) -> None:
        self._nav = nav
        self._i = index
        self.k1 = 3.0 / time_constant_s
        self.k2 = 3.0 / time_constant_s**2
        self.k3 = 1.0 / time_constant_s**3

    @property
    def position(self) -> float:
        return self._nav.item(self._i)

    @position.setter
    def position(self, value: float) -> None:
        self._nav[self._i] = value

    @property
    def velocity(self) -> float:
        return self._nav.item(self._i + 1)

    @velocity.setter
    def velocity(self, value: float) -> None:
        self._nav[self._i + 1] = value

    @property
    def bias(self) -> float:
        return self._nav.item(self._i + 2)

    def propagate(self, acceleration: float, dt: float) -> None:
        acceleration += self.bias
        self.position += (self.velocity + 0.5 * acceleration * dt) * dt
        self.velocity += acceleration * dt

    def correct_position(self, measured: float, dt: float) -> None:
        _correct_position(self._nav, self._i, measured, dt, self.k1, self.k2, self.k3)

    def correct_velocity(self, measured: float, gain_dt: float) -> None:
        _correct_velocity(self._nav, self._i, measured, gain_dt)


class _ForceHistory:
    """(time [s], integral of the NED specific force [m/s]) rows, oldest first.

    ``rows[start:end]`` hold them (columns t, north, east, down); the gyro step's kernel
    appends and drops rows older than FORCE_HISTORY_S (keeping at least two), moving
    them to the front when the end is reached; ``grow`` doubles the room.
    """

    __slots__ = ("rows", "span")

    def __init__(self, rows: int = FORCE_HISTORY_ROWS) -> None:
        self.rows = np.zeros((rows, 4))
        self.span = np.zeros(2, dtype=np.int64)  # start, end

    def grow(self) -> None:
        """Twice the rows, the kept ones moved to the front."""
        start, end = self.span.tolist()
        rows = np.zeros((2 * len(self.rows), 4))
        rows[: end - start] = self.rows[start:end]
        self.rows = rows
        self.span[:] = (0, end - start)

    def at(self, time_s: float) -> Vector | None:
        """The integral [m/s] at the sample nearest ``time_s`` (None: none near enough)."""
        found, n, e, d = _history_at(self.rows, self.span, time_s)
        return (n, e, d) if found else None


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
        self._north = _Axis(self._nav, NAV_NORTH, c.horizontal_time_constant_s)
        self._east = _Axis(self._nav, NAV_EAST, c.horizontal_time_constant_s)
        self._down = _Axis(self._nav, NAV_DOWN, c.vertical_time_constant_s)  # -altitude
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
        # (time [s], integral of the NED specific force [m/s]) at every IMU step
        self._force_history = _ForceHistory()
        # (time the fix was true [s], GPS velocity NED [m/s]) over the window
        self._gps_velocities: deque[tuple[float, Vector]] = deque()
        self._gps_gravity_ned: Vector | None = None
        self._gps_gravity_time = 0.0
        gains = np.empty(9)
        gains[G_KP], gains[G_KI], gains[G_KH] = (
            c.attitude_kp_per_s,
            c.attitude_ki_per_s2,
            c.heading_kp_per_s,
        )
        gains[G_TURN_FRACTION] = c.turn_heading_gain_fraction
        gains[G_GRAVITY_GATE] = c.gravity_gate_fraction
        gains[G_RAW_GATE] = c.raw_gravity_gate_fraction
        gains[G_BIAS_LIMIT] = c.gyro_bias_limit_radps
        gains[G_BIAS_MAX_RATE] = c.bias_learning_max_rate_radps
        gains[G_BIAS_MAX_ERROR] = c.bias_learning_max_error
        self._gains = gains  # (mahony_step's, G_* slots)

    # -- readings ---------------------------------------------------------------------

    def update(self, reading: Reading) -> None:
        """Take one reading (any sensor) stamped ``reading.time_s`` [s]."""
        time_s = reading.time_s
        if time_s > self._time:  # max(self._time, time_s)
            self._time = time_s
        handler = _HANDLERS.get(type(reading))
        if handler is None:
            handler = _handler_for(type(reading))
        if handler is not None:
            handler(self, reading)

    def update_all(self, readings: Iterable[Reading]) -> None:
        """``update`` each reading in turn (one call for a step's readings)."""
        handlers = _HANDLERS
        for reading in readings:
            time_s = reading.time_s
            if time_s > self._time:
                self._time = time_s
            kind = type(reading)
            if kind is AccelReading:  # (``_on_accel`` inlined)
                self._accel = reading.specific_force_body_mps2
                if not self._aligned and self._mag is not None:
                    self._align()
                continue
            if kind is MagReading:  # (``_on_mag`` inlined)
                self._mag = reading.field_body_gauss
                if not self._aligned and self._accel is not None:
                    self._align()
                continue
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
        """Coarse alignment: roll and pitch from gravity, heading from the field."""
        assert self._accel is not None and self._mag is not None
        fx, fy, fz = self._accel
        roll = math.atan2(-fy, -fz)
        pitch = math.atan2(fx, math.hypot(fy, fz))
        self._q = frames.euler_to_quaternion(roll, pitch, 0.0)
        dcm = frames.quaternion_to_dcm(*self._q)
        mn, me, _ = _rotate(dcm, self._mag)
        heading = math.atan2(-me, mn) + self._declination_rad
        self._q = frames.euler_to_quaternion(roll, pitch, heading)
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
        accel, mag, gravity = self._accel, self._mag, self._gps_gravity_ned
        inputs = 0
        if accel is not None:
            inputs |= MAHONY_ACCEL
        else:
            accel = _ZERO
        if mag is not None:
            inputs |= MAHONY_MAG
        else:
            mag = _ZERO
        if gravity is not None and time_s - self._gps_gravity_time <= GPS_ACCEL_MAX_AGE_S:
            inputs |= MAHONY_GPS_GRAVITY
        else:
            gravity = _ZERO
        history = self._force_history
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
        air_n, air_e = _air_velocity(q, self._air_direction_body, self._tas)  # (one kernel)
        gain = min(dt / self.config.dead_reckoning_time_constant_s, 1.0)
        self._north.velocity += gain * (air_n + self._wind_ne[0] - self._north.velocity)
        self._east.velocity += gain * (air_e + self._wind_ne[1] - self._east.velocity)

    @property
    def _accel_ned(self) -> Vector:
        """The latest acceleration estimate, NED [m/s^2]."""
        nav = self._nav
        return (nav.item(NAV_ACCEL), nav.item(NAV_ACCEL + 1), nav.item(NAV_ACCEL + 2))

    def _force_integral_at(self, time_s: float) -> Vector | None:
        """The specific-force integral [m/s] at the IMU sample nearest ``time_s``."""
        return self._force_history.at(time_s)

    def _update_gps_gravity(self, fix_time_s: float, velocity: Vector) -> None:
        """Gravity (NED) [m/s^2] over the window: delta GPS velocity minus force integral."""
        c = self.config
        valid_time = fix_time_s - c.gps_latency_s  # when the fix was true
        self._gps_velocities.append((valid_time, velocity))
        while len(self._gps_velocities) > 2 and (
            self._gps_velocities[1][0] <= valid_time - c.gps_acceleration_window_s + 1e-9
        ):
            self._gps_velocities.popleft()
        (t0, v0), (t1, v1) = self._gps_velocities[0], self._gps_velocities[-1]
        if not c.gps_acceleration_compensation or t1 - t0 < 0.5 * c.gps_acceleration_window_s:
            return
        # (the integral at t0 and t1, ``_force_integral_at``, and the difference: one kernel)
        history = self._force_history
        found, gravity = _gps_gravity(history.rows, history.span, t0, t1, v0, v1)
        if not found:
            return
        self._gps_gravity_ned = gravity
        self._gps_gravity_time = fix_time_s

    def _air_velocity_ne(self, dcm: tuple[float, ...]) -> tuple[float, float]:
        """Horizontal air velocity, NED [m/s]: true airspeed along the learnt direction.

        The direction, in the body, is what the GPS showed the air velocity to be
        (angle of attack, sideslip and the estimate's own heading error together).
        """
        d = _rotate(dcm, self._air_direction_body)
        return self._tas * d[0], self._tas * d[1]

    def _learn_air_data(self, velocity_ned: Vector, dt: float) -> None:
        """Wind (NE, slow) and the air velocity's direction in the body (fast), low-passed.

        A body-fixed error (sideslip, heading error) turns with the aircraft and is
        taken by the fast body term; a constant wind stays when the aircraft turns and
        ends in the slow NE term.
        """
        c = self.config
        self._wind_ne, self._air_direction_body = _air_data_step(  # (one kernel)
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
        if dt > 0.0:  # (the altitude and the correction of the down axis: one kernel)
            down = self._down
            _correct_baro(
                self._nav, reading.pressure_pa, self._baro_offset_m, dt, down.k1, down.k2, down.k3
            )

    def _on_airspeed(self, reading: AirspeedReading) -> None:
        """Calibrated airspeed, then true airspeed in the barometer's air (one kernel)."""
        baro = self._baro
        if baro is not None:
            self._cas, self._tas = _airspeeds(
                reading.differential_pressure_pa, True, baro.temperature_k, baro.pressure_pa
            )
        else:
            self._cas, self._tas = _airspeeds(reading.differential_pressure_pa, False, 0.0, 0.0)

    def _on_gps(self, reading: GpsReading) -> None:
        """A 3D fix, moved forward by the latency, corrects the horizontal channels."""
        c = self.config
        if reading.fix_type < GpsFixType.FIX_3D:
            self._gps_ok = False
            self._gps_velocities.clear()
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
        self._update_gps_gravity(reading.time_s, reading.velocity_ned_mps)
        if dt > 0.0:  # position, then the fix's velocity moved forward by L: one kernel
            n_axis, e_axis = self._north, self._east
            _correct_gps(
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

    def _velocity_ned(self) -> Vector:
        return (self._north.velocity, self._east.velocity, self._down.velocity)

    def estimate(self) -> Estimate:
        """The current estimate (time of the latest reading)."""
        q = self._q
        if self._euler_q is not q:  # (the gyro step gives them with each new attitude)
            self._euler, self._euler_q = _euler_wrapped(*q), q
        roll, pitch, heading = self._euler
        nav = self._nav.tolist()
        north, east = nav[NAV_NORTH], nav[NAV_EAST]
        home = self.home
        if home is not None:
            # (the radii of the home, kept: the GPS's ned_offset_to_geodetic, to the bit)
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

    @property
    def gyro_bias_radps(self) -> Vector:
        """The estimated gyro bias, body FRD [rad/s]."""
        return self._bias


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


# Distance [m] moved before the declination is evaluated again: it changes by ~0.01
# deg/km at mid latitudes (WMM2025 charts), far below the heading target of 2 deg.
DECLINATION_CELL_M = 10_000.0


@kernel
def _integrate_quaternion(q: Quaternion, rates: Vector, dt: float) -> Quaternion:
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
            down = _rotate_back(dcm, gps_gravity_ned)
            gate = gains[G_GRAVITY_GATE]
        else:
            down = (-accel[0], -accel[1], -accel[2])
            gate = gains[G_RAW_GATE]
        size = _norm(down)
        if not abs(size - gravity) > gate * gravity:
            measured = (down[0] / size, down[1] / size, down[2] / size)
            gx, gy, gz = _cross(measured, (dcm[6], dcm[7], dcm[8]))  # C^T (0, 0, 1)
    mx = my = mz = 0.0
    if inputs & MAHONY_MAG:  # heading correction about NED down only, into the body
        mn, me, _ = _rotate(dcm, mag)
        # (not math.hypot: numba's and CPython's differ in the last bit now and then)
        size = math.sqrt(mn * mn + me * me)
        if size != 0.0:
            ref_n, ref_e = math.cos(declination_rad), math.sin(declination_rad)
            yaw_error = (mn * ref_e - me * ref_n) / size
            mx, my, mz = _rotate_back(dcm, (0.0, 0.0, yaw_error))
    kp, kh, ki = gains[G_KP], gains[G_KH], gains[G_KI]
    # the raw specific force within the raw gravity gate of 1 g: straight flight
    near_one_g = has_accel and (abs(_norm(accel) - gravity) <= gains[G_RAW_GATE] * gravity)
    if has_accel and not near_one_g:
        kh *= gains[G_TURN_FRACTION]
    limit = gains[G_BIAS_LIMIT]
    error = math.sqrt(gx * gx + gy * gy + gz * gz + mx * mx + my * my + mz * mz)
    # the bias integrator runs in straight, unaccelerated flight only: in a turn the
    # references are rotated by the estimate itself (the GPS gravity by the heading,
    # the levelled field by the tilt, through the dip), and it would learn that
    # coupling as a bias; PX4's attitude_estimator_q likewise below a spin rate
    if error < gains[G_BIAS_MAX_ERROR] and (
        near_one_g and not _norm(gyro) > gains[G_BIAS_MAX_RATE]
    ):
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
    q = _integrate_quaternion(q, corrected, dt)
    f_ned = _ZERO
    if has_accel:
        f_ned = _rotate(frames.quaternion_to_dcm(q[0], q[1], q[2], q[3]), accel)
    return q, bias, rates, f_ned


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
    [m/s^2] appended to the integral history (``_ForceHistory``: rows, span) and, plus
    gravity, propagating the three axes of ``nav`` (NAV_* slots, in place; the
    arithmetic of ``_Axis.propagate``). Returns (q, gyro bias [rad/s], rates [rad/s],
    (roll, pitch, heading wrapped) [rad] of q, rows still free in the history).
    """
    q, bias, rates, f_ned = mahony_step(
        q, bias, gyro, accel, mag, gps_gravity_ned, inputs, gravity, declination_rad, gains, dt
    )
    roll, pitch, heading = frames.quaternion_to_euler(q[0], q[1], q[2], q[3])
    start, end = span[0], span[1]
    # (full: the caller grows the rows when none are left, so this is a guard only)
    if inputs & MAHONY_ACCEL and end - start < rows.shape[0]:
        fn, fe, fd = f_ned
        sn = se = sd = 0.0
        if end > start:
            sn, se, sd = rows[end - 1, 1], rows[end - 1, 2], rows[end - 1, 3]
        if end == rows.shape[0]:  # move the kept rows to the front (grow keeps room)
            kept = end - start
            for k in range(kept):
                for j in range(4):
                    rows[k, j] = rows[start + k, j]
            start, end = 0, kept
        rows[end, 0] = time_s
        rows[end, 1] = sn + fn * dt
        rows[end, 2] = se + fe * dt
        rows[end, 3] = sd + fd * dt
        end += 1
        horizon = time_s - FORCE_HISTORY_S
        while end - start > 2 and rows[start, 0] < horizon:
            start += 1
        span[0], span[1] = start, end
        for axis, force in ((NAV_NORTH, fn), (NAV_EAST, fe), (NAV_DOWN, fd + gravity)):
            acceleration = force + nav[axis + 2]
            nav[axis] += (nav[axis + 1] + 0.5 * acceleration * dt) * dt
            nav[axis + 1] += acceleration * dt
            nav[NAV_ACCEL + axis // 3] = acceleration
    room = rows.shape[0] - (end - start)
    return q, bias, rates, (roll, pitch, frames.wrap_pi(heading)), room


@kernel
def _correct_position(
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
def _correct_velocity(nav: np.ndarray, i: int, measured: float, gain_dt: float) -> None:
    """The axis at ``nav[i:i + 3]`` pulled toward a velocity fix [m/s] by gain * dt."""
    velocity = nav[i + 1]
    if gain_dt > 1.0:  # min(gain_dt, 1)
        gain_dt = 1.0
    nav[i + 1] = velocity + gain_dt * (measured - velocity)


@kernel
def _history_at(
    rows: np.ndarray, span: np.ndarray, time_s: float
) -> tuple[bool, float, float, float]:
    """(found, the force integral [m/s] of the row nearest ``time_s``): ``_ForceHistory.at``.

    Not found: no rows, or the oldest later than ``time_s`` by more than an IMU step.
    """
    start, end = span[0], span[1]
    if end == start or rows[start, 0] > time_s + MAX_IMU_STEP_S:
        return False, 0.0, 0.0, 0.0
    low, high = start, end  # bisect_left: the first row at or after time_s
    while low < high:
        middle = (low + high) // 2
        if rows[middle, 0] < time_s:
            low = middle + 1
        else:
            high = middle
    i = end - 1 if end - 1 < low else low
    if i > start and abs(rows[i - 1, 0] - time_s) < abs(rows[i, 0] - time_s):
        i -= 1
    return True, rows[i, 1], rows[i, 2], rows[i, 3]


@kernel
def _gps_gravity(
    rows: np.ndarray, span: np.ndarray, t0: float, t1: float, v0: Vector, v1: Vector
) -> tuple[bool, Vector]:
    """(found, gravity NED [m/s^2]) of GPS velocities v0 at t0 and v1 at t1 [s, m/s].

    The change of velocity less the change of the specific-force integral
    (``_history_at`` at t0 and t1), over t1 - t0: ``Estimator._update_gps_gravity``'s
    arithmetic. Not found: either look-up found no row.
    """
    found0, x0, x1, x2 = _history_at(rows, span, t0)
    found1, y0, y1, y2 = _history_at(rows, span, t1)
    if not (found0 and found1):
        return False, _ZERO
    dt = t1 - t0
    return True, (
        ((v1[0] - v0[0]) - (y0 - x0)) / dt,
        ((v1[1] - v0[1]) - (y1 - x1)) / dt,
        ((v1[2] - v0[2]) - (y2 - x2)) / dt,
    )


@kernel
def _correct_gps(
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

    ``_correct_position`` of the north and east axes (their k1, k2, k3) dt [s] after
    the last fix, then ``_correct_velocity`` of the three axes by ``gain_dt`` toward
    the fix's velocity moved forward by ``latency`` [s] with the estimated
    acceleration: ``Estimator._on_gps``'s calls, in its order.
    """
    _correct_position(nav, NAV_NORTH, north, dt, north_gains[0], north_gains[1], north_gains[2])
    _correct_position(nav, NAV_EAST, east, dt, east_gains[0], east_gains[1], east_gains[2])
    an, ae, ad = nav[NAV_ACCEL], nav[NAV_ACCEL + 1], nav[NAV_ACCEL + 2]
    _correct_velocity(nav, NAV_NORTH, vn + an * latency, gain_dt)
    _correct_velocity(nav, NAV_EAST, ve + ae * latency, gain_dt)
    _correct_velocity(nav, NAV_DOWN, vd + ad * latency, gain_dt)


@kernel
def _correct_baro(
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
    reference ``offset_m`` [m]; ``_correct_position`` with the down axis's gains:
    ``Estimator._on_baro``'s arithmetic.
    """
    altitude = _pressure_altitude_m(pressure_pa) + offset_m
    _correct_position(nav, NAV_DOWN, -altitude, dt, k1, k2, k3)


@kernel
def _euler_wrapped(q0: float, q1: float, q2: float, q3: float) -> Vector:
    """(roll, pitch, heading wrapped into [-pi, pi)) [rad] of a quaternion, in one call.

    ``frames.quaternion_to_euler`` and ``frames.wrap_pi`` of its heading.
    """
    roll, pitch, heading = frames.quaternion_to_euler(q0, q1, q2, q3)
    return roll, pitch, frames.wrap_pi(heading)


@kernel
def _air_velocity(q: Quaternion, direction_body: Vector, tas: float) -> tuple[float, float]:
    """Horizontal air velocity, NED [m/s]: ``Estimator._air_velocity_ne`` of attitude q.

    True airspeed [m/s] along the learnt direction ``direction_body`` (body FRD).
    """
    d = _rotate(frames.quaternion_to_dcm(q[0], q[1], q[2], q[3]), direction_body)
    return tas * d[0], tas * d[1]


@kernel
def _air_data_step(
    q: Quaternion,
    direction_body: Vector,
    tas: float,
    wind_ne: tuple[float, float],
    velocity_ned: Vector,
    wind_gain: float,
    direction_gain: float,
) -> tuple[tuple[float, float], Vector]:
    """(wind NE [m/s], air direction in the body): ``Estimator._learn_air_data``'s step.

    The wind low-passed by ``wind_gain`` toward the ground velocity ``velocity_ned``
    [m/s] less the air velocity (``_air_velocity``), then the direction by
    ``direction_gain`` toward the air velocity in the body over ``tas`` [m/s].
    """
    dcm = frames.quaternion_to_dcm(q[0], q[1], q[2], q[3])
    d = _rotate(dcm, direction_body)
    air_n, air_e = tas * d[0], tas * d[1]
    vn, ve, vd = velocity_ned
    wn, we = wind_ne
    wn, we = wn + wind_gain * (vn - air_n - wn), we + wind_gain * (ve - air_e - we)
    u, v, w = _rotate_back(dcm, (vn - wn, ve - we, vd))
    du, dv, dw = direction_body
    k = direction_gain
    return (wn, we), (du + k * (u / tas - du), dv + k * (v / tas - dv), dw + k * (w / tas - dw))


@kernel
def _airspeeds(
    differential_pa: float, has_baro: bool, temperature_k: float, pressure_pa: float
) -> tuple[float, float]:
    """(calibrated, true) airspeed [m/s] of a differential pressure [Pa].

    Negative pressures read as zero; the true airspeed in the barometer's air (T [K],
    p [Pa]) when there is one, else the calibrated: ``Estimator._on_airspeed``.
    """
    impact = 0.0 if differential_pa < 0.0 else differential_pa  # max(dp, 0.0), to the bit
    cas = atmosphere.calibrated_airspeed_mps(impact)
    if not has_baro:
        return cas, cas
    return cas, atmosphere.true_airspeed_from_calibrated_mps(cas, temperature_k, pressure_pa)
