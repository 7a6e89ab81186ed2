"""The flight log: one row of truth, estimate, demands and controls per record interval.

A row is a flat list of floats in the C_* columns below (``log_row``), so that a long
flight's log is one float64 array; NaN where a value is not known (no truth, no
estimate, no home, no autopilot status yet). Altitudes are above home [m], speeds
[m/s], angles [rad], north/east of home [m] in the autopilot's frame, cross-track
+ right of the leg.
"""

import math
from typing import Protocol

from sitl import frames
from sitl.autopilot.control.guidance import leg_cross_track_m
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import NavKind, NavTarget
from sitl.autopilot.status import AutopilotStatus
from sitl.compile.jit import kernel
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls

# Columns of FlightResult.log. Altitudes above home [m], speeds [m/s], angles [rad],
# north/east of home [m] in the autopilot's frame; cross-track + right of the leg.
(
    C_T,  # simulated time [s]
    C_ACTIVE,  # 1 once the autopilot flies (0 while the start controls are held)
    C_MODE,  # autopilot Mode number
    C_SEQ,  # mission item of the target, -1 none
    C_LEG,  # 1 when the target is a straight leg
    C_XTRACK,  # the autopilot's cross-track (on its estimate) [m]; circle: r - R
    C_XTRACK_TRUE,  # the truth's cross-track of the same leg/circle [m]
    C_NU,  # L1 angle [rad]
    C_CIRCLE,  # 1 on a loiter circle (phase "circle")
    C_ALT,  # truth altitude above home
    C_ALT_EST,
    C_ALT_CMD,
    C_TAS,  # truth true airspeed
    C_TAS_EST,
    C_TAS_CMD,
    C_ALPHA,  # truth angle of attack
    C_NORTH,  # truth
    C_EAST,
    C_NORTH_EST,
    C_EAST_EST,
    C_ROLL,  # truth roll, pitch, heading
    C_PITCH,
    C_HEADING,
    C_ATT_ERR,  # estimate vs truth: rotation angle [rad]
    C_HEADING_ERR,  # [rad]
    C_POS_ERR,  # 3D [m]
    C_BANK_CMD,
    C_PITCH_CMD,
    C_AILERON,
    C_ELEVATOR,
    C_RUDDER,
    C_THROTTLE,
    C_GPS_OK,
) = range(33)


LOG_COLUMNS = 33


def _cross_track(
    kind: NavKind | None, target: NavTarget, north: float, east: float
) -> tuple[float, float]:
    """The truth's cross-track [m] of a LEG (+ right) or LOITER (r - R), and is-a-leg."""
    if kind is NavKind.LEG and target.start_ne_m is not None:
        return leg_cross_track_m(target.start_ne_m, target.target_ne_m, north, east), 1.0
    if kind is NavKind.LOITER:
        cn, ce = target.target_ne_m
        return math.hypot(north - cn, east - ce) - target.radius_m, 0.0
    return math.nan, 0.0


@kernel
def _truth_angles(
    q0: float, q1: float, q2: float, q3: float, heading_est_rad: float
) -> tuple[float, float, float, float]:
    """(roll, pitch, heading, heading error) [rad] of a body -> NED quaternion.

    ``frames.quaternion_to_euler`` and ``frames.wrap_pi(heading_est_rad - heading)``
    in one call (the log row's; the same compiled arithmetic, the same bits).
    """
    roll, pitch, heading = frames.quaternion_to_euler(q0, q1, q2, q3)
    return roll, pitch, heading, frames.wrap_pi(heading_est_rad - heading)


class TruthLike(Protocol):
    """What a log row reads of the truth (sitl.model.truth.Truth, bridge's HilState)."""

    @property
    def lat_deg(self) -> float: ...
    @property
    def lon_deg(self) -> float: ...
    @property
    def alt_msl_m(self) -> float: ...
    @property
    def quaternion(self) -> tuple[float, float, float, float]: ...
    @property
    def true_airspeed_mps(self) -> float: ...


def log_row(
    time_s: float,
    active: bool,
    status: AutopilotStatus | None,
    controls: Controls,
    home: LocalFrame | None,
    truth: TruthLike | None,
    estimate: Estimate | None,
    alpha_rad: float = math.nan,
) -> list[float]:
    """One log row (C_* columns): NaN for what is not known (no truth, estimate, home).

    ``status``: the autopilot's last (None while the start controls are held);
    ``alpha_rad``: the truth's angle of attack (NaN: not known).
    """
    nan = math.nan
    north = east = north_est = east_est = alt = alt_est = tas = tas_est = nan
    roll = pitch = heading = attitude_err = heading_err = pos_err = gps_ok = nan
    if home is not None:
        if truth is not None:
            qt = truth.quaternion
            north, east = home.to_ne(truth.lat_deg, truth.lon_deg)
            # (the Euler angles and the estimate's heading error: one kernel call)
            roll, pitch, heading, heading_off = _truth_angles(
                qt[0], qt[1], qt[2], qt[3], 0.0 if estimate is None else estimate.heading_rad
            )
            alt, tas = truth.alt_msl_m - home.alt_msl_m, truth.true_airspeed_mps
        if estimate is not None:
            north_est, east_est = home.to_ne(estimate.lat_deg, estimate.lon_deg)
            alt_est, tas_est = estimate.alt_msl_m - home.alt_msl_m, estimate.airspeed_mps
            gps_ok = float(estimate.gps_ok)
            if truth is not None:
                qe = estimate.quaternion
                dot = abs(qe[0] * qt[0] + qe[1] * qt[1] + qe[2] * qt[2] + qe[3] * qt[3])
                attitude_err = 2.0 * math.acos(min(1.0, dot))
                heading_err = heading_off  # (wrap_pi(estimate.heading_rad - heading))
                pos_err = math.dist((north_est, east_est, alt_est), (north, east, alt))
    mode = seq = leg = xtrack = xtrack_true = nu = circle = nan
    alt_cmd = tas_cmd = bank_cmd = pitch_cmd = nan
    if status is not None:
        mode = float(int(status.mode))
        target = status.target
        seq = -2.0 if target is None else (-1.0 if target.seq is None else float(target.seq))
        alt_cmd, tas_cmd = status.alt_cmd_rel_m, status.airspeed_cmd_mps
        bank_cmd, pitch_cmd = status.bank_cmd_rad, status.pitch_cmd_rad
        if status.guidance is not None and target is not None:
            g = status.guidance
            xtrack, nu, circle = g.cross_track_m, g.nu_rad, float(g.phase == "circle")
            if truth is not None:
                xtrack_true, leg = _cross_track(target.kind, target, north, east)
    return [
        time_s,
        float(active),
        mode,
        seq,
        leg,
        xtrack,
        xtrack_true,
        nu,
        circle,
        alt,
        alt_est,
        alt_cmd,
        tas,
        tas_est,
        tas_cmd,
        alpha_rad,
        north,
        east,
        north_est,
        east_est,
        roll,
        pitch,
        heading,
        attitude_err,
        heading_err,
        pos_err,
        bank_cmd,
        pitch_cmd,
        controls.aileron,
        controls.elevator,
        controls.rudder,
        controls.throttle,
        gps_ok,
    ]
