"""The estimated state: what the autopilot knows of the aircraft.

``Estimate`` is built by the ``Estimator`` from sensor readings, or from ground truth
(``Estimate.from_truth``, so the autopilot can also fly on the truth, ``--truth``).
"""

from typing import NamedTuple

from sitl.autopilot.estimator.geometry import Quaternion, Vector, euler_wrapped
from sitl.environment import atmosphere
from sitl.geodesy import north_east_m
from sitl.model.truth import Truth


class Estimate(NamedTuple):
    """The estimated state at ``time_s`` [s].

    quaternion: body FRD -> NED (w, x, y, z); roll, pitch, heading [rad] (the book's
    Euler angles, heading TRUE, in [-pi, pi)); body rates FRD [rad/s]; geodetic
    lat/lon [deg]; altitude MSL [m]; north/east of the home [m]; velocity over the
    ground NED [m/s]; true and calibrated airspeed [m/s]; gps_ok: a 3D fix is in use.
    Immutable (a named tuple); a changed copy is ``estimate._replace(field=value)``.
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
        roll, pitch, heading = euler_wrapped(*quaternion)  # (heading in [-pi, pi))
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
