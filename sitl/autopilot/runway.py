"""Runway operations: when a take-off starts, its climb's end, a landing's phases.

The laws live in control/takeoff.py and control/landing.py; this module sequences
them for the autopilot. On the ground (wheels within ``GROUND_START_MAX_HEIGHT_M``
of the field, slower than the rotate speed, nearly still) a take-off is a runway
take-off: NAV_TAKEOFF, TAKEOFF mode, and AUTO whose first NAV item is not a
take-off (it climbs to the take-off altitude, or the item's altitude if lower, on
the runway heading first). A NAV_LAND is flown from the approach to the stop. At
most one of the two is under way; each phase reports an ``AutopilotEvent``.
Heights are above home [m], positions north/east of home [m].
"""

import math

from sitl.autopilot.control.attitude import AttitudeState
from sitl.autopilot.control.landing import LandingOutput, LandingState, landing_step, start_landing
from sitl.autopilot.control.takeoff import (
    TakeoffOutput,
    TakeoffState,
    start_takeoff,
    takeoff_step,
    wheel_height_m,
)
from sitl.autopilot.control.tecs import TecsState
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.mission.executor import (
    Command,
    MissionExecutor,
    NavKind,
    NavPosition,
    NavTarget,
)
from sitl.autopilot.params import AutopilotParams
from sitl.autopilot.status import AutopilotEvent

# A start counts as on the ground below this wheel height [m] (and below the rotate
# speed, nearly still): the barometer may read a few metres off at rest (2-3 m seen),
# and nothing that slow is flying.
GROUND_START_MAX_HEIGHT_M = 10.0
# A runway take-off starts only this slow over the ground [m/s] (from rest, a taxi).
TAKEOFF_START_MAX_GROUND_SPEED_MPS = 10.0


class Runway:
    """The runway take-off or landing under way, and the field's height as measured."""

    def __init__(self, params: AutopilotParams) -> None:
        """Nothing under way, the field not measured."""
        self.params = params
        self.takeoff: TakeoffState | None = None
        self.takeoff_seq: int | None = None  # the NAV_TAKEOFF (or item) it flies for
        self.landing: LandingState | None = None
        self.landing_seq: int | None = None
        # the estimate's height above home at rest on the field [m] (None: not measured)
        self.field_alt_rel_m: float | None = None

    @property
    def busy(self) -> bool:
        """Whether a take-off or a landing is under way."""
        return self.takeoff is not None or self.landing is not None

    def clear(self) -> None:
        """Neither a take-off nor a landing under way (the field's height is kept)."""
        self.takeoff = self.landing = None
        self.takeoff_seq = self.landing_seq = None

    def on_ground(self, estimate: Estimate, position: NavPosition) -> bool:
        """A ground start: wheels near the field, below the rotate speed, nearly still.

        (A touch of the ground in flight is not one: it goes on with its item.)
        """
        p = self.params
        vn, ve, _ = estimate.velocity_ned_mps
        return (
            wheel_height_m(position, p) < GROUND_START_MAX_HEIGHT_M
            and estimate.calibrated_airspeed_mps < p.takeoff_rotate_cas_mps
            and math.hypot(vn, ve) < TAKEOFF_START_MAX_GROUND_SPEED_MPS
        )

    # --- take-off
    def begin_takeoff(
        self,
        estimate: Estimate,
        position: NavPosition,
        alt_rel_m: float,
        pitch_rad: float | None,
        seq: int | None,
        why: str,
        toward_ne: tuple[float, float] | None = None,
    ) -> AutopilotEvent:
        """Start a runway take-off to ``alt_rel_m`` (for item ``seq``); its event."""
        takeoff = start_takeoff(position, estimate, alt_rel_m, pitch_rad, self.params, toward_ne)
        self.takeoff, self.takeoff_seq = takeoff, seq
        heading = math.degrees(takeoff.line.heading_rad) % 360.0
        return AutopilotEvent(
            estimate.time_s,
            "takeoff",
            f"runway take-off ({why}) on heading {heading:.0f} deg to {alt_rel_m:.0f} m",
            seq,
            {"alt_rel_m": alt_rel_m, "heading_rad": takeoff.line.heading_rad},
        )

    def auto_takeoff(
        self,
        target: NavTarget | None,
        estimate: Estimate,
        position: NavPosition,
        executor: MissionExecutor,
        takeoff_alt_rel_m: float,
    ) -> AutopilotEvent | None:
        """In AUTO on the ground, none under way: a take-off for ``target`` (its event).

        A NAV_TAKEOFF item flies its altitude, pitch (param1 [deg], 0: the
        profile's) and direction (toward its position, if it has one); any other
        item first climbs on the runway heading to ``takeoff_alt_rel_m``, or to the
        item's altitude if lower. None: no take-off (a landing, airborne, or this
        item's take-off already flown).
        """
        if target is None or target.kind is NavKind.LAND:
            return None
        if target.seq == self.takeoff_seq or not self.on_ground(estimate, position):
            return None
        item = executor.items[target.seq] if target.seq is not None else None
        if item is not None and item.command == Command.NAV_TAKEOFF:
            pitch = math.radians(item.param1) if item.param1 > 0.0 else None
            toward = None
            if item.lat_deg != 0.0 or item.lon_deg != 0.0:
                toward = executor.frame.to_ne(item.lat_deg, item.lon_deg)
            return self.begin_takeoff(
                estimate, position, target.alt_rel_m, pitch, target.seq, "NAV_TAKEOFF", toward
            )
        alt = takeoff_alt_rel_m
        if 0.0 < target.alt_rel_m < alt:
            alt = target.alt_rel_m
        return self.begin_takeoff(estimate, position, alt, None, None, "AUTO from the ground")

    def takeoff_step(
        self, estimate: Estimate, position: NavPosition, attitude: AttitudeState, dt_s: float
    ) -> TakeoffOutput:
        """One step of the take-off under way; the runway's height is measured on it."""
        assert self.takeoff is not None
        out = takeoff_step(self.takeoff, estimate, position, attitude, self.params, dt_s)
        self.takeoff = out.state
        self.field_alt_rel_m = out.state.ground_alt_rel_m  # the runway, as measured
        return out

    def end_takeoff(
        self, time_s: float, position: NavPosition, how: str = "done"
    ) -> AutopilotEvent:
        """The take-off's climb is over (``how``: "done", "ended by <mode>"); its event."""
        self.takeoff = None
        return AutopilotEvent(
            time_s,
            "takeoff",
            f"take-off climb {how} at {position.alt_rel_m:.0f} m",
            self.takeoff_seq,
            {"alt_rel_m": position.alt_rel_m},
        )

    # --- landing
    def landing_step(
        self,
        target: NavTarget,
        estimate: Estimate,
        position: NavPosition,
        attitude: AttitudeState,
        tecs: TecsState,
        alt_held_rel_m: float,
        dt_s: float,
    ) -> tuple[LandingOutput, list[AutopilotEvent]]:
        """One step of the landing of ``target``, and the events of its phases.

        A new landing (another target) starts its approach from the altitude held
        (``alt_held_rel_m``, at least the gear's height) toward the field as measured
        at the take-off (the gear's height if not).
        """
        p, now = self.params, estimate.time_s
        events: list[AutopilotEvent] = []
        if self.landing is None or self.landing_seq != target.seq:
            start = target.start_ne_m if target.start_ne_m is not None else position.ne
            approach_alt = max(alt_held_rel_m, p.gear_height_m)
            field = p.gear_height_m if self.field_alt_rel_m is None else self.field_alt_rel_m
            self.landing = start_landing(
                start, target.target_ne_m, approach_alt, position.course_rad, field
            )
            self.landing_seq = target.seq
            events.append(AutopilotEvent(now, "landing", "landing: approach", target.seq))
        before = self.landing.phase
        out = landing_step(self.landing, estimate, position, attitude, tecs, p, dt_s)
        self.landing = out.state
        if out.state.phase is not before:
            numbers = {
                "alt_rel_m": position.alt_rel_m,
                "sink_mps": estimate.velocity_ned_mps[2],
                "airspeed_mps": estimate.airspeed_mps,
                "cross_track_m": out.state.line.cross_track_m(position.ne),
            }
            events.append(
                AutopilotEvent(
                    now, "landing", f"landing: {out.state.phase.value}", target.seq, numbers
                )
            )
        return out, events
