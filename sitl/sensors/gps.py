"""The GNSS receiver: position [deg, deg, m MSL], NED velocity [m/s], accuracies, fix.

A reading at time t reports the truth of t - latency_s (the receiver's solution
reaches the autopilot late; a delay line keeps the truths in between). Position
error, per NED axis: a slow Gauss-Markov error (atmosphere, orbits, multipath) plus a
small epoch-to-epoch white scatter; velocity error: white. ``eph_m`` / ``epv_m`` are
the model's own per-axis 1-sigma horizontal / vertical position errors, which is how
PX4's EKF2 uses them (as the std of each of north and east; HIL_GPS carries them in
cm). A GPS_LOSS fault reports no fix (fix type 0, no satellites, accuracies inf) and
holds the last fixed solution; at the fault's end the fix is back.
"""

import math
from dataclasses import dataclass
from enum import IntEnum

from sitl import frozen
from sitl.geodesy import ned_offset_to_geodetic
from sitl.model.truth import Truth
from sitl.sensors.faults import FaultEffects, FaultKind
from sitl.sensors.noise import NoiseSpec, Seed, random_walk_for_steady_state
from sitl.sensors.sensor import Sensor

# Rate [Hz]: 10 Hz (docs/MODEL.md section 18; PX4 takes HIL_GPS at 5-20 Hz,
# docs/PROTOCOL.md section 1).
GPS_RATE_HZ = 10.0

# Latency [s]: PX4-SITL_gazebo-classic gazebo_gps_plugin.cpp, kGpsDelay = 0.12 s.
GPS_LATENCY_S = 0.12

# Horizontal accuracy: u-blox NEO-M9N datasheet (UBX-19014285), 1.5 m CEP. For a
# circular normal error of per-axis std sigma, CEP = sqrt(2 ln 2) sigma = 1.1774 sigma.
GPS_HORIZONTAL_CEP_M = 1.5
CEP_PER_SIGMA = math.sqrt(2.0 * math.log(2.0))
GPS_HORIZONTAL_SIGMA_M = GPS_HORIZONTAL_CEP_M / CEP_PER_SIGMA  # 1.27 m per axis
# Vertical: satellites are all above the horizon, so VDOP exceeds HDOP; 1.5 x is typical.
GPS_VERTICAL_TO_HORIZONTAL = 1.5
GPS_VERTICAL_SIGMA_M = GPS_VERTICAL_TO_HORIZONTAL * GPS_HORIZONTAL_SIGMA_M  # 1.91 m
# Epoch-to-epoch white scatter of a receiver's filtered solution (our choice: a
# decimetre). Larger values trip EKF2's on-ground drift check (EKF2_REQ_HDRIFT 0.1 m/s).
GPS_HORIZONTAL_WHITE_SIGMA_M = 0.1
GPS_VERTICAL_WHITE_SIGMA_M = GPS_VERTICAL_TO_HORIZONTAL * GPS_HORIZONTAL_WHITE_SIGMA_M
# Correlation time of the slow error: Beard & McLain, "Small Unmanned Aircraft" (2012),
# section 7.5, GPS Gauss-Markov model with k_GPS = 1/1100 s^-1.
GPS_ERROR_CORRELATION_TIME_S = 1100.0

# Velocity noise per axis [m/s]: NEO-M9N datasheet velocity accuracy 0.05 m/s; vertical
# scaled as the position.
GPS_HORIZONTAL_VELOCITY_SIGMA_MPS = 0.05
GPS_VERTICAL_VELOCITY_SIGMA_MPS = GPS_VERTICAL_TO_HORIZONTAL * GPS_HORIZONTAL_VELOCITY_SIGMA_MPS

# Satellites used: a typical open-sky count (EKF2 needs >= EKF2_REQ_NSATS = 6).
GPS_SATELLITES_VISIBLE = 10

# Below this ground speed the course over ground is reported unknown (None): ten
# times the velocity noise, where noise would swing the course by more than 6 deg.
GPS_COURSE_MIN_SPEED_MPS = 10.0 * GPS_HORIZONTAL_VELOCITY_SIGMA_MPS


class GpsFixType(IntEnum):
    """Fix types, numbered as MAVLink's GPS_FIX_TYPE (HIL_GPS.fix_type)."""

    NO_GPS = 0  # what a GPS_LOSS fault reports
    NO_FIX = 1
    FIX_2D = 2
    FIX_3D = 3


@dataclass(frozen=True, slots=True)
class GpsReading:
    """GNSS solution reported at ``time_s`` [s] (of the truth latency_s earlier).

    Geodetic latitude and longitude [deg], altitude above mean sea level [m],
    velocity over the ground in NED [m/s], ground speed [m/s], course over ground
    [deg clockwise from true north, 0-360; None when too slow], per-axis 1-sigma
    horizontal / vertical position and per-axis speed accuracies [m, m, m/s].
    """

    time_s: float
    fix_type: GpsFixType
    satellites_visible: int
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    velocity_ned_mps: tuple[float, float, float]
    ground_speed_mps: float
    course_over_ground_deg: float | None
    eph_m: float
    epv_m: float
    speed_accuracy_mps: float


@dataclass(frozen=True)
class GpsConfig:
    """GNSS receiver rate, latency and errors (per NED axis)."""

    rate_hz: float = GPS_RATE_HZ
    latency_s: float = GPS_LATENCY_S
    horizontal_sigma_m: float = GPS_HORIZONTAL_SIGMA_M  # total, per axis
    vertical_sigma_m: float = GPS_VERTICAL_SIGMA_M  # total
    horizontal_white_sigma_m: float = GPS_HORIZONTAL_WHITE_SIGMA_M  # part of the total
    vertical_white_sigma_m: float = GPS_VERTICAL_WHITE_SIGMA_M
    error_correlation_time_s: float = GPS_ERROR_CORRELATION_TIME_S
    horizontal_velocity_sigma_mps: float = GPS_HORIZONTAL_VELOCITY_SIGMA_MPS
    vertical_velocity_sigma_mps: float = GPS_VERTICAL_VELOCITY_SIGMA_MPS
    satellites_visible: int = GPS_SATELLITES_VISIBLE
    course_min_speed_mps: float = GPS_COURSE_MIN_SPEED_MPS

    def __post_init__(self) -> None:
        """The white scatter is a part of the total error."""
        if self.horizontal_white_sigma_m > self.horizontal_sigma_m:
            raise ValueError("horizontal_white_sigma_m exceeds horizontal_sigma_m")
        if self.vertical_white_sigma_m > self.vertical_sigma_m:
            raise ValueError("vertical_white_sigma_m exceeds vertical_sigma_m")
        if self.satellites_visible < 0:
            raise ValueError(f"satellites_visible must be >= 0, got {self.satellites_visible}")

    @property
    def slow_sigma_m(self) -> tuple[float, float, float]:
        """Std of the Gauss-Markov position error, N, E, D [m]."""
        h = math.sqrt(self.horizontal_sigma_m**2 - self.horizontal_white_sigma_m**2)
        v = math.sqrt(self.vertical_sigma_m**2 - self.vertical_white_sigma_m**2)
        return (h, h, v)

    def position_noise(self) -> NoiseSpec:
        """NED position error model [m]; the slow error starts from its stationary law."""
        tau = self.error_correlation_time_s
        slow = self.slow_sigma_m
        return NoiseSpec(
            white_sigma=(
                self.horizontal_white_sigma_m,
                self.horizontal_white_sigma_m,
                self.vertical_white_sigma_m,
            ),
            turn_on_sigma=slow,
            random_walk=tuple(random_walk_for_steady_state(s, tau) for s in slow),
            correlation_time_s=tau,
        )

    def velocity_noise(self) -> NoiseSpec:
        """NED velocity error model [m/s]."""
        h, v = self.horizontal_velocity_sigma_mps, self.vertical_velocity_sigma_mps
        return NoiseSpec(white_sigma=(h, h, v))


# The position error is measured as an offset from the truth [m, NED].
_NO_OFFSET = (0.0, 0.0, 0.0)

_gps_reading = frozen.constructor(GpsReading)


class Gps(Sensor[GpsReading]):
    """GNSS receiver; BIAS faults shift the position, NED [m]; GPS_LOSS drops the fix."""

    supported_faults = frozenset(
        {FaultKind.STUCK, FaultKind.BIAS, FaultKind.NOISE, FaultKind.DROPOUT, FaultKind.GPS_LOSS}
    )
    primary_dim = 3

    def __init__(
        self,
        config: GpsConfig | None = None,
        seed: Seed = 0,
        *,
        name: str = "gps",
        noise_scale: float = 1.0,
    ) -> None:
        """A receiver whose error streams are keyed by (seed, name)."""
        self.config = config or GpsConfig()
        super().__init__(name, self.config.rate_hz, self.config.latency_s)
        self.position_error = self.noise_channel(
            self.config.position_noise(), 3, "position", seed, noise_scale
        )
        self.velocity = self.noise_channel(
            self.config.velocity_noise(), 3, "velocity", seed, noise_scale
        )
        self._noise_scale = noise_scale
        self._clean_accuracies = self._accuracies(1.0)
        self._last_fix: GpsReading | None = None

    def _accuracies(self, noise_scale: float) -> tuple[float, float, float]:
        """(eph, epv, speed accuracy) [m, m, m/s] with white noise times noise_scale."""
        c, k = self.config, self._noise_scale
        slow_h, _, slow_v = c.slow_sigma_m
        eph = k * math.hypot(slow_h, noise_scale * c.horizontal_white_sigma_m)
        epv = k * math.hypot(slow_v, noise_scale * c.vertical_white_sigma_m)
        return eph, epv, k * noise_scale * c.horizontal_velocity_sigma_mps

    def _measure_clean(self, truth: Truth, time_s: float) -> GpsReading:
        """The receiver's solution of ``truth``, stamped ``time_s``, no faults."""
        dn, de, dd = self.position_error.add3(_NO_OFFSET)
        vn, ve, vd = self.velocity.add3(truth.velocity_ned_mps)
        return self._fix(truth, time_s, (dn, de, dd), (vn, ve, vd), self._clean_accuracies)

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> GpsReading:
        """The receiver's solution of ``truth``, stamped ``time_s``."""
        dn, de, dd = self.position_error.measure(_NO_OFFSET, effects.noise_scale, effects.bias)
        vn, ve, vd = self.velocity.measure(truth.velocity_ned_mps, effects.noise_scale)
        if effects.gps_loss:
            held = self._last_fix
            lat, lon, alt = (
                (held.lat_deg, held.lon_deg, held.alt_msl_m)
                if held is not None
                else ned_offset_to_geodetic(
                    truth.lat_deg, truth.lon_deg, truth.alt_msl_m, dn, de, dd
                )
            )
            velocity = held.velocity_ned_mps if held is not None else (vn, ve, vd)
            return GpsReading(
                time_s=time_s,
                fix_type=GpsFixType.NO_GPS,
                satellites_visible=0,
                lat_deg=lat,
                lon_deg=lon,
                alt_msl_m=alt,
                velocity_ned_mps=velocity,
                ground_speed_mps=math.hypot(velocity[0], velocity[1]),
                course_over_ground_deg=None,
                eph_m=math.inf,
                epv_m=math.inf,
                speed_accuracy_mps=math.inf,
            )
        accuracies = self._accuracies(effects.noise_scale)
        return self._fix(truth, time_s, (dn, de, dd), (vn, ve, vd), accuracies)

    def _fix(
        self,
        truth: Truth,
        time_s: float,
        offset_ned_m: tuple[float, float, float],
        velocity_ned_mps: tuple[float, float, float],
        accuracies: tuple[float, float, float],
    ) -> GpsReading:
        """A 3D fix at ``truth``'s position moved by ``offset_ned_m`` [m], kept as the last fix."""
        dn, de, dd = offset_ned_m
        vn, ve, _ = velocity_ned_mps
        lat, lon, alt = ned_offset_to_geodetic(
            truth.lat_deg, truth.lon_deg, truth.alt_msl_m, dn, de, dd
        )
        speed = math.hypot(vn, ve)
        course = (
            math.degrees(math.atan2(ve, vn)) % 360.0
            if speed >= self.config.course_min_speed_mps
            else None
        )
        eph, epv, sacc = accuracies
        fix = _gps_reading(
            time_s=time_s,
            fix_type=GpsFixType.FIX_3D,
            satellites_visible=self.config.satellites_visible,
            lat_deg=lat,
            lon_deg=lon,
            alt_msl_m=alt,
            velocity_ned_mps=velocity_ned_mps,
            ground_speed_mps=speed,
            course_over_ground_deg=course,
            eph_m=eph,
            epv_m=epv,
            speed_accuracy_mps=sacc,
        )
        self._last_fix = fix
        return fix
