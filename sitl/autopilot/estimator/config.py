"""The estimator's tuning: gains, time constants, gates, and ``EstimatorConfig``.

Each default with its reason or source; ``EstimatorConfig`` carries the ones a run may
change, the module constants the fixed ones.
"""

import math
from dataclasses import dataclass
from datetime import date

from sitl.autopilot.estimator.geometry import Vector
from sitl.sensors.gps import GPS_HORIZONTAL_SIGMA_M, GPS_LATENCY_S
from sitl.sensors.magnetometer import MAG_DEFAULT_DATE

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
# Learning of the air velocity's direction in the body [s]: faster than the wind, to
# follow the angle of attack of a turn's load and tell body-fixed errors from wind.
AIR_DIRECTION_TIME_CONSTANT_S = 5.0
# Longest gap between IMU samples [s] that is integrated (longer: a restart).
MAX_IMU_STEP_S = 0.1
# Below this airspeed [m/s] no air-velocity dead reckoning (on the ground).
MIN_DEAD_RECKONING_AIRSPEED_MPS = 10.0
# Distance [m] moved before the declination is evaluated again: it changes by ~0.01
# deg/km at mid latitudes (WMM2025 charts), far below the heading target of 2 deg.
DECLINATION_CELL_M = 10_000.0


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
