"""Navigation: where the aircraft is in the home frame, the mode's target, L1 on it.

The position is north/east of home [m], the height above home [m] and the course
over the ground [rad] (the heading when slower than a metre a second). A mode's own
target (RTL, LOITER, GUIDED, TAKEOFF) is chosen once at the mode's entry; the
mission's targets come from the executor (mission/executor.py). ``guide`` flies
either with L1 (control/guidance.py): a leg, a loiter circle, or a course through a
point.
"""

import math

from sitl.autopilot.control import guidance
from sitl.autopilot.control.guidance import GuidanceOutput
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import NavKind, NavPosition, NavTarget
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import AutopilotParams
from sitl.geodesy import LocalFrame

# Below this ground speed [m/s] the course is the heading (the velocity's direction
# is noise).
COURSE_MIN_GROUND_SPEED_MPS = 1.0
# A COURSE target is flown as a leg to a point this far [m] along the course.
COURSE_LEG_LENGTH_M = 1.0e5

# (module-level names for the update's hot path: a global look-up, not two attributes)
_atan2, _hypot = math.atan2, math.hypot
# A named tuple built from a tuple of all its fields (as the named tuple's own _make does).
_new_tuple = tuple.__new__


def nav_position(estimate: Estimate, frame: LocalFrame) -> NavPosition:
    """The estimate's position in ``frame`` (north, east, up from its origin [m]), course."""
    north, east = frame.to_ne(estimate.lat_deg, estimate.lon_deg)
    vn, ve, _ = estimate.velocity_ned_mps
    if _hypot(vn, ve) > COURSE_MIN_GROUND_SPEED_MPS:
        course = _atan2(ve, vn)
    else:
        course = estimate.heading_rad
    alt_rel = estimate.alt_msl_m - frame.alt_msl_m
    position: NavPosition = _new_tuple(NavPosition, (north, east, alt_rel, course))
    return position


def loiter_at(
    center_ne: tuple[float, float], alt_rel_m: float, params: AutopilotParams
) -> NavTarget:
    """A loiter circle of ``params.loiter_radius_m`` round ``center_ne`` [m] at ``alt_rel_m``."""
    return NavTarget(NavKind.LOITER, center_ne, alt_rel_m, radius_m=params.loiter_radius_m)


def mode_target(
    mode: Mode,
    position: NavPosition,
    alt_now_rel_m: float,
    home: LocalFrame | None,
    guided: tuple[float, float, float] | None,
    takeoff_alt_rel_m: float,
    params: AutopilotParams,
) -> NavTarget | None:
    """The target of a mode entered at ``position`` (None: AUTO's are the mission's).

    RTL circles home at ``params.rtl_alt_rel_m`` (None: the altitude held,
    ``alt_now_rel_m``); LOITER circles where it was entered at the altitude held;
    GUIDED circles ``guided`` (lat, lon [deg], alt above home [m]) or, without one,
    loiters; TAKEOFF climbs on the course of its entry to ``takeoff_alt_rel_m``.
    """
    if mode is Mode.RTL:
        alt = params.rtl_alt_rel_m if params.rtl_alt_rel_m is not None else alt_now_rel_m
        return loiter_at((0.0, 0.0), alt, params)
    if mode is Mode.LOITER:
        return loiter_at(position.ne, alt_now_rel_m, params)
    if mode is Mode.GUIDED:
        if guided is not None and home is not None:
            lat, lon, alt = guided
            return loiter_at(home.to_ne(lat, lon), alt, params)
        return loiter_at(position.ne, alt_now_rel_m, params)
    if mode is Mode.TAKEOFF:
        return NavTarget(
            NavKind.COURSE, position.ne, takeoff_alt_rel_m, course_rad=position.course_rad
        )
    return None


def guide(
    target: NavTarget, estimate: Estimate, position: NavPosition, params: AutopilotParams
) -> GuidanceOutput:
    """L1's demand for ``target`` (a LEG, a LOITER or a COURSE) from ``position``."""
    p = params
    vn, ve, _ = estimate.velocity_ned_mps
    if target.kind is NavKind.LEG:
        start = target.start_ne_m if target.start_ne_m is not None else position.ne
        return guidance.l1_leg(
            position.ne,
            (vn, ve),
            start,
            target.target_ne_m,
            p.l1_period_s,
            p.l1_damping,
            estimate.heading_rad,
        )
    if target.kind is NavKind.LOITER:
        return guidance.l1_loiter(
            position.ne,
            (vn, ve),
            target.target_ne_m,
            target.radius_m,
            target.direction,
            p.l1_period_s,
            p.l1_damping,
            estimate.heading_rad,
        )
    # COURSE: a leg along the course through the point where it started
    far = COURSE_LEG_LENGTH_M
    end = (
        target.target_ne_m[0] + far * math.cos(target.course_rad),
        target.target_ne_m[1] + far * math.sin(target.course_rad),
    )
    return guidance.l1_leg(
        position.ne,
        (vn, ve),
        target.target_ne_m,
        end,
        p.l1_period_s,
        p.l1_damping,
        estimate.heading_rad,
    )
