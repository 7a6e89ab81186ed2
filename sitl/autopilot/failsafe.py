"""Failsafes: what the autopilot does when a link, the GPS or a limit is lost.

``Failsafes.check`` runs once per autopilot update, before the mode's target is
flown, and returns what to do (``FailsafeAction``): each action has a message for
the ground station (the autopilot turns it into an AutopilotEvent of kind
"failsafe"). ArduPlane's meanings, our names (params.py):

- GCS heartbeat loss: ``fs_gcs_enable`` (FS_GCS_ENABL) 1: no heartbeat for
  ``fs_gcs_timeout_s`` (FS_LONG_TIMEOUT) after one was heard -> RTL, once per loss;
  0 (the default, as ArduPlane's): continue.
- GPS loss (always on): ``estimate.gps_ok`` False -> hold the heading, the altitude
  (the estimate's, barometric) and the cruise speed while the estimator
  dead-reckons; the fix back for GPS_SETTLE_S -> RTL.
- Altitude floor: below ``min_alt_rel_m`` (FENCE_ALT_MIN; 0 off) in AUTO, RTL,
  LOITER or GUIDED -> wings level and climb to the floor + ``min_alt_margin_m``
  before anything else (and in those modes no altitude below floor + margin is
  commanded: the autopilot clamps the targets).
- Geofence circle: farther than ``fence_radius_m`` (FENCE_RADIUS; 0 off) from home
  -> RTL (again if another mode is chosen while still outside).

None acts on the ground (not ``in_air``), nor the GCS, floor and GPS ones while a
runway take-off or a landing is under way (ArduPlane too goes on landing on a GCS
failsafe; a landing's approach dead-reckons through a GPS loss). Times [s], heights above home [m],
positions north/east of home [m].
"""

import math
from dataclasses import dataclass

from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import NavPosition
from sitl.autopilot.params import AutopilotParams

# After a GPS loss the hold goes on this long [s] with the fix back before the RTL:
# the estimator's attitude needs a window of good GPS velocities to be trusted in a
# turn again (an RTL turn at once after 40 s without fix dived the c172 into the
# ground with a 20-50 deg pitch error in the estimate; measured).
GPS_SETTLE_S = 10.0


@dataclass(frozen=True)
class FailsafeAction:
    """What a failsafe asks for: kind "rtl", "gps-hold", "gps-back", "floor", "floor-clear"."""

    kind: str
    message: str
    numbers: dict[str, float]


@dataclass(frozen=True)
class FailsafeContext:
    """What the checks look at, besides the estimate and position."""

    time_s: float
    mode_name: str
    armed: bool
    in_air: bool
    busy: bool  # a runway take-off or a landing under way
    floor_modes: bool  # the mode is one the floor guards (AUTO, RTL, LOITER, GUIDED)
    last_gcs_heartbeat_s: float | None


class Failsafes:
    """The failsafes' memory; ``check`` once per update."""

    def __init__(self, params: AutopilotParams) -> None:
        """No failsafe active."""
        self.params = params
        self.gcs_lost = False
        self.gps_lost = False
        self.gps_hold: tuple[float, float] | None = None  # heading [rad], alt above home [m]
        self.gps_back_s: float | None = None  # when the fix came back during a hold [s]
        self.below_floor = False
        self.outside_fence = False

    @property
    def holding_gps(self) -> bool:
        """True while the GPS-loss hold flies the aircraft."""
        return self.gps_hold is not None

    def check(
        self, context: FailsafeContext, estimate: Estimate, position: NavPosition
    ) -> list[FailsafeAction]:
        """The actions due now (each failsafe reports once per occurrence)."""
        actions: list[FailsafeAction] = []
        if not (context.armed and context.in_air):
            self.gps_hold = None
            self.below_floor = False
            return actions
        actions.extend(self._gcs(context))
        actions.extend(self._gps(context, estimate, position))
        actions.extend(self._floor(context, position))
        actions.extend(self._fence(context, position))
        return actions

    def _gcs(self, context: FailsafeContext) -> list[FailsafeAction]:
        p, last = self.params, context.last_gcs_heartbeat_s
        if p.fs_gcs_enable == 0 or last is None:
            return []
        silent_s = context.time_s - last
        if silent_s <= p.fs_gcs_timeout_s:
            self.gcs_lost = False
            return []
        if self.gcs_lost or context.busy:
            return []
        self.gcs_lost = True
        return [
            FailsafeAction(
                "rtl",
                f"failsafe: ground station heartbeat lost for {silent_s:.1f} s: RTL",
                {"silent_s": silent_s},
            )
        ]

    def _gps(
        self, context: FailsafeContext, estimate: Estimate, position: NavPosition
    ) -> list[FailsafeAction]:
        if not estimate.gps_ok:
            self.gps_back_s = None
            if self.gps_lost:
                return []
            self.gps_lost = True
            if context.busy or not context.floor_modes:
                return [FailsafeAction("gps-lost", "failsafe: GPS lost", {})]
            self.gps_hold = (estimate.heading_rad, position.alt_rel_m)
            return [
                FailsafeAction(
                    "gps-hold",
                    "failsafe: GPS lost: holding heading "
                    f"{math.degrees(estimate.heading_rad) % 360.0:.0f} deg and "
                    f"{position.alt_rel_m:.0f} m, dead-reckoning",
                    {"heading_rad": estimate.heading_rad, "alt_rel_m": position.alt_rel_m},
                )
            ]
        if not self.gps_lost:
            return []
        if self.gps_hold is None:
            self.gps_lost = False
            return [FailsafeAction("gps-back", "failsafe: GPS fix back", {})]
        # the hold goes on until the estimator has had the fix for GPS_SETTLE_S
        if self.gps_back_s is None:
            self.gps_back_s = context.time_s
            return []
        if context.time_s - self.gps_back_s < GPS_SETTLE_S:
            return []
        self.gps_lost = False
        self.gps_hold = None
        self.gps_back_s = None
        return [FailsafeAction("rtl", f"failsafe: GPS fix back for {GPS_SETTLE_S:.0f} s: RTL", {})]

    def _floor(self, context: FailsafeContext, position: NavPosition) -> list[FailsafeAction]:
        p = self.params
        if p.min_alt_rel_m <= 0.0 or context.busy or not context.floor_modes:
            self.below_floor = False
            return []
        if self.below_floor:
            if position.alt_rel_m >= p.min_alt_rel_m + p.min_alt_margin_m:
                self.below_floor = False
                return [
                    FailsafeAction(
                        "floor-clear",
                        f"failsafe: {position.alt_rel_m:.0f} m, above the floor again",
                        {"alt_rel_m": position.alt_rel_m},
                    )
                ]
            return []
        if position.alt_rel_m >= p.min_alt_rel_m:
            return []
        self.below_floor = True
        return [
            FailsafeAction(
                "floor",
                f"failsafe: {position.alt_rel_m:.0f} m, below the {p.min_alt_rel_m:.0f} m "
                "floor: climbing",
                {"alt_rel_m": position.alt_rel_m, "floor_m": p.min_alt_rel_m},
            )
        ]

    def _fence(self, context: FailsafeContext, position: NavPosition) -> list[FailsafeAction]:
        p = self.params
        if p.fence_radius_m <= 0.0:
            return []
        distance = math.hypot(*position.ne)
        if distance <= p.fence_radius_m:
            self.outside_fence = False
            return []
        if self.outside_fence and context.mode_name == "RTL":
            return []
        again = self.outside_fence
        self.outside_fence = True
        if context.mode_name == "RTL":
            return [
                FailsafeAction(
                    "fence",
                    f"failsafe: geofence breached, {distance:.0f} m from home (already RTL)",
                    {"distance_m": distance},
                )
            ]
        what = "still outside" if again else "breached"
        return [
            FailsafeAction(
                "rtl",
                f"failsafe: geofence {what}, {distance:.0f} m from home "
                f"(radius {p.fence_radius_m:.0f} m): RTL",
                {"distance_m": distance},
            )
        ]
