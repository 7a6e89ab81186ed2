"""The built-in autopilot: an ``Estimate`` in, ``Controls`` out, in ArduPlane's modes.

One ``update(estimate, dt)`` is the recipe, written once:

    position in the home frame -> [navigation: failsafe checks -> mode (mission
    executor, RTL, loiter, guided) -> target -> L1 guidance] -> bank; TECS -> pitch,
    throttle -> inner loops -> Controls

It is called at the loop rate (``params.loop_rate_hz``, ArduPlane's SCHED_LOOP_RATE,
50 Hz: the caller's schedule, sitl.autopilot.flight.loop) and runs the bracketed
navigation at ``params.nav_rate_hz`` (10 Hz, ArduPlane's ``navigate`` task) on
simulated time, holding the target and L1's lateral acceleration in between (the
bank is made from it every update, as ArduPlane's nav_roll_cd). A mode change or a
command that changes the mission, the home or the guided point runs the navigation
at the next update. Take-off and landing (their own steering) and the GPS-loss hold
run at the loop rate.

Modes keep ArduPlane's numbers (ArduPlane/mode.h, the HEARTBEAT custom_mode). Stick
modes (MANUAL, STABILIZE, FBWA) read ``pilot`` (sticks in [-1, 1], throttle in
[0, 1]); with no pilot, centred sticks and the trim throttle. AUTO flies the mission
and returns to launch at its end; RTL flies home and loiters at the RTL altitude;
LOITER circles where it was entered; GUIDED circles a point set by
``set_guided_target``; TAKEOFF climbs on the course of its entry to
``takeoff_alt_rel_m`` and then loiters there.

On the ground (wheels within a metre of the field, slower than the rotate speed)
a take-off is a runway take-off (takeoff.py): NAV_TAKEOFF, TAKEOFF mode, and AUTO
whose first NAV item is not a take-off (it climbs to ``takeoff_alt_rel_m``, or the
item's altitude if lower, on the runway heading first). NAV_LAND is flown by
landing.py; stopped on the runway at the mission's end, the autopilot disarms.
The failsafes (failsafe.py) are checked before the mode's target is flown; each
reports an event of kind "failsafe".
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

from sitl.autopilot.control import guidance
from sitl.autopilot.control.attitude import (
    MIN_CONTROL_AIRSPEED_MPS,
    AttitudeState,
    attitude_step,
    bank_for_lateral_accel_rad,
)
from sitl.autopilot.control.guidance import GuidanceOutput
from sitl.autopilot.control.landing import LandingState, LandPhase, landing_step, start_landing
from sitl.autopilot.control.takeoff import (
    TakeoffPhase,
    TakeoffState,
    start_takeoff,
    takeoff_step,
    wheel_height_m,
    wrap_pi,
)
from sitl.autopilot.control.tecs import TecsOutput, TecsState, tecs_attitude_step
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.failsafe import FailsafeAction, FailsafeContext, Failsafes
from sitl.autopilot.mission.executor import (
    TAKEOFF_ALT_TOLERANCE_M,
    Command,
    MissionExecutor,
    MissionItem,
    NavKind,
    NavPosition,
    NavTarget,
)
from sitl.autopilot.params import AutopilotParams
from sitl.constants import STANDARD_GRAVITY_MPS2
from sitl.geodesy import LocalFrame
from sitl.limits import clip_python as clip
from sitl.model.state import Controls

# A start counts as on the ground below this wheel height [m] (and below the rotate
# speed, nearly still): the barometer may read a few metres off at rest (2-3 m seen),
# and nothing that slow is flying.
GROUND_START_MAX_HEIGHT_M = 10.0
# Above this height over home [m] (or faster than the minimum airspeed) the vehicle
# counts as in the air: disarming is refused and EXTENDED_SYS_STATE says "in air".
IN_AIR_HEIGHT_M = 5.0
# ArduPlane's TKOFF_ALT default [m above home].
DEFAULT_TAKEOFF_ALT_REL_M = 50.0
# A runway take-off starts only this slow over the ground [m/s] (from rest, a taxi).
TAKEOFF_START_MAX_GROUND_SPEED_MPS = 10.0
# GPS-loss hold: the heading error is turned out over this time [s], at a turn rate
# within a standard-rate turn's 3 deg/s (the bank limit: takeoff_max_bank_rad).
HEADING_HOLD_TIME_CONSTANT_S = 10.0
GPS_HOLD_MAX_TURN_RATE_RADPS = math.radians(3.0)
# The GPS-loss hold's own roll (gyro-integrated) is pulled toward the coordinated
# turn's bank over this time [s]: long against the ~1 s lag of the yaw rate behind
# the bank, short against the drift of a bias-corrected gyro.
GPS_HOLD_ROLL_TIME_S = 10.0


class Mode(IntEnum):
    """ArduPlane flight modes (ArduPlane/mode.h Mode::Number)."""

    MANUAL = 0
    STABILIZE = 2
    FBWA = 5
    AUTO = 10
    RTL = 11
    LOITER = 12
    TAKEOFF = 13
    GUIDED = 15


STICK_MODES = frozenset({Mode.MANUAL, Mode.STABILIZE, Mode.FBWA})
# A navigation update is due this early [s] (the sum of the loop's periods drifts).
NAV_TIME_TOLERANCE_S = 1e-9
# The modes the altitude floor and the GPS-loss hold guard.
FLOOR_MODES = frozenset({Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.GUIDED})
# (module-level names for the update's hot path: a global look-up, not two attributes)
_atan2, _hypot = math.atan2, math.hypot
_LAND = NavKind.LAND
# A named tuple built from a tuple of all its fields (as the named tuple's own _make does).
_new_tuple = tuple.__new__


@dataclass(frozen=True)
class PilotInput:
    """Sticks in [-1, 1] (+ right, + nose up, + nose right) and throttle [0, 1]."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    throttle: float | None = None  # None: the trim throttle


@dataclass(frozen=True)
class AutopilotEvent:
    """A mode change, a mission event or a home set at ``time_s`` [s]."""

    time_s: float
    kind: str  # "mode", "home", "arm", "failsafe", "takeoff", "landing", or a MissionEvent
    # kind ("reached", "warning", "landed", ...)
    message: str
    seq: int | None = None
    numbers: dict[str, float] = field(default_factory=dict)


class AutopilotStatus(NamedTuple):
    """What the autopilot did in its last update (demands SI, frames as in Estimate).

    (A NamedTuple: immutable, and built at every update for a fraction of a frozen
    dataclass's cost.)
    """

    time_s: float
    mode: Mode
    target: NavTarget | None
    guidance: GuidanceOutput | None
    bank_cmd_rad: float
    pitch_cmd_rad: float
    alt_cmd_rel_m: float
    airspeed_cmd_mps: float
    tecs: TecsOutput | None
    controls: Controls
    in_air: bool = True
    phase: str | None = None  # take-off or landing phase ("roll", "flare", ...), else None


class Autopilot:
    """The built-in autopilot; ``update`` at the loop rate (any rate, typically 50 Hz)."""

    def __init__(
        self,
        params: AutopilotParams,
        mission: Sequence[MissionItem] = (),
        home: LocalFrame | None = None,
        mode: Mode = Mode.AUTO,
        takeoff_alt_rel_m: float = DEFAULT_TAKEOFF_ALT_REL_M,
        armed: bool = True,
    ) -> None:
        """``home`` None: the position of the first estimate becomes the home.

        ``armed`` False: the vehicle waits, throttle closed and brakes on, the mission
        not started, until ``arm`` (a ground station's command).
        """
        self.params = params
        self.armed = armed
        self.last_gcs_heartbeat_s: float | None = None
        self._airspeed_override_mps: float | None = None
        self.mission_items = tuple(mission)
        self.home = home
        self.mode = mode
        self.takeoff_alt_rel_m = takeoff_alt_rel_m
        self.pilot = PilotInput()
        self.events: list[AutopilotEvent] = []
        self.status: AutopilotStatus | None = None
        self.executor: MissionExecutor | None = None
        self._attitude = AttitudeState()
        self._tecs = TecsState()
        self._mode_target: NavTarget | None = None  # RTL, LOITER, GUIDED, TAKEOFF targets
        self._guided: tuple[float, float, float] | None = None  # lat, lon [deg], alt rel [m]
        self._mission_events_seen = 0
        self._pending_mode: Mode | None = mode
        self._last_position: NavPosition | None = None
        self._last_estimate: Estimate | None = None
        # the estimate's height above home at rest on the field [m] (None: not measured)
        self._field_alt_rel_m: float | None = None
        self._takeoff: TakeoffState | None = None
        self._takeoff_seq: int | None = None  # the NAV_TAKEOFF (or item) it flies for
        self._landing: LandingState | None = None
        self._landing_seq: int | None = None
        self.landed = False  # stopped on the runway after a landing
        self.failsafes = Failsafes(params)
        self._hold_roll_rad: float | None = None  # the GPS-loss hold's own roll [rad]
        self._hold_heading_rad: float | None = None  # and its directional gyro [rad]
        # navigation at params.nav_rate_hz: its next time [s], the target and the L1
        # output (with the target it was computed for) held until then
        self._next_nav_s = -math.inf
        self._nav_forced = True
        self._nav_target: NavTarget | None = None
        self._nav_guide: tuple[NavTarget, GuidanceOutput] | None = None
        if home is not None:
            self._make_executor(home)

    # --- commands
    def set_mode(self, mode: Mode, time_s: float | None = None, reason: str = "commanded") -> None:
        """Change mode now (``time_s`` for the event) or, without a time, at the next update."""
        if time_s is None or self._last_position is None:
            self._pending_mode = mode
            return
        self._enter(mode, time_s, reason, self._last_position)

    def set_guided_target(self, lat_deg: float, lon_deg: float, alt_rel_m: float) -> None:
        """The point GUIDED circles (lat, lon [deg], alt above home [m]); switch with set_mode."""
        self._guided = (lat_deg, lon_deg, alt_rel_m)
        self._nav_forced = True
        if self.mode is Mode.GUIDED and self.home is not None:
            self._mode_target = self._loiter_at(self.home.to_ne(lat_deg, lon_deg), alt_rel_m)

    def arm(self, time_s: float) -> str | None:
        """Arm (None) or say why not; arming in AUTO starts the mission at its current item."""
        if self.armed:
            return None
        self.armed = True
        self.landed = False
        self._takeoff = self._landing = None
        self._takeoff_seq = self._landing_seq = None
        self.events.append(AutopilotEvent(time_s, "arm", "armed"))
        self._nav_forced = True
        if (
            self.mode is Mode.AUTO
            and self.executor is not None
            and self.home is not None  # (always, with an executor)
            and self._last_position is not None
        ):
            seq = self.executor.current if self.executor.current is not None else 0
            self.executor = self._new_executor(self.home)
            self.executor.set_current(seq, time_s, self._last_position)
        return None

    def disarm(self, time_s: float, force: bool = False) -> str | None:
        """Disarm (None) or say why not (in flight, unless ``force``)."""
        if not self.armed:
            return None
        if not force and self.in_air:
            return "in the air: disarm refused (force it to cut the engine)"
        self.armed = False
        self.events.append(AutopilotEvent(time_s, "arm", "disarmed"))
        return None

    @property
    def in_air(self) -> bool:
        """True when the last estimate was airborne (above the field or flying speed)."""
        status = self.status
        return status is not None and status.in_air

    def set_mission(self, items: Sequence[MissionItem], time_s: float) -> None:
        """Replace the mission; it starts from its first item (now, if flying AUTO)."""
        self.mission_items = tuple(items)
        self._mission_events_seen = 0
        self._nav_forced = True
        if self.home is not None:
            self.executor = self._new_executor(self.home)
        self.events.append(
            AutopilotEvent(time_s, "mission", f"mission of {len(self.mission_items)} items")
        )

    def set_current(self, seq: int, time_s: float) -> None:
        """Fly mission item ``seq`` next (MISSION_SET_CURRENT); ValueError if out of range."""
        if not 0 <= seq < len(self.mission_items):
            raise ValueError(f"mission item {seq} out of range 0..{len(self.mission_items) - 1}")
        if self.home is None or self._last_position is None:
            raise ValueError("no position yet")
        self.executor = self._new_executor(self.home)
        self.executor.set_current(seq, time_s, self._last_position)
        self._mission_events_seen = 0
        self._nav_forced = True

    @property
    def current_seq(self) -> int | None:
        """The mission item being flown (None before the start and after the end)."""
        return None if self.executor is None else self.executor.current

    @property
    def mission_complete(self) -> bool:
        """True once the mission's last item is done."""
        return self.executor is not None and self.executor.complete

    def set_home(self, lat_deg: float, lon_deg: float, alt_msl_m: float, time_s: float) -> None:
        """Move home (DO_SET_HOME); the mission's altitudes stay relative to the new home."""
        self.home = LocalFrame(lat_deg, lon_deg, alt_msl_m)
        self._nav_forced = True
        current = self.current_seq
        self.executor = self._new_executor(self.home)
        if current is not None and self._last_position is not None:
            self.executor.set_current(current, time_s, self._position_from(self.home))
        self._mission_events_seen = 0
        self.events.append(
            AutopilotEvent(time_s, "home", f"home set to {lat_deg:.7f}, {lon_deg:.7f}")
        )

    def set_airspeed(self, airspeed_mps: float | None) -> None:
        """Command this airspeed [m/s] (DO_CHANGE_SPEED); None: back to the mission's/cruise."""
        self._airspeed_override_mps = airspeed_mps

    def gcs_heartbeat(self, time_s: float) -> None:
        """A ground station's heartbeat arrived (the GCS failsafe's input)."""
        self.last_gcs_heartbeat_s = time_s

    def _position_from(self, frame: LocalFrame) -> NavPosition:
        assert self._last_estimate is not None
        return self._position(self._last_estimate, frame)

    # --- the step
    def update(self, estimate: Estimate, dt_s: float) -> Controls:
        """Controls for the next ``dt_s`` [s] from the estimate (see the module docstring)."""
        p = self.params
        now = estimate.time_s
        if self.home is None:
            self.home = LocalFrame(estimate.lat_deg, estimate.lon_deg, estimate.alt_msl_m)
            self._make_executor(self.home)
            self.events.append(AutopilotEvent(now, "home", "home set at the first estimate"))
        executor = self.executor
        frame = executor.frame if executor is not None else self.home
        self.home = frame
        # (``_position`` inlined: the same arithmetic)
        north, east = frame.to_ne(estimate.lat_deg, estimate.lon_deg)
        vn, ve, _ = estimate.velocity_ned_mps
        course = _atan2(ve, vn) if _hypot(vn, ve) > 1.0 else estimate.heading_rad
        alt_rel = estimate.alt_msl_m - frame.alt_msl_m
        position = _new_tuple(NavPosition, (north, east, alt_rel, course))
        self._last_position = position
        self._last_estimate = estimate
        airspeed = estimate.airspeed_mps
        in_air = alt_rel > IN_AIR_HEIGHT_M or airspeed > p.min_airspeed_mps
        if not self.armed:
            # disarmed: nothing moves, the mission waits (modes may still change)
            if self._pending_mode is not None:
                mode, self._pending_mode = self._pending_mode, None
                self._enter(mode, now, "start" if self.status is None else "commanded", position)
            controls = Controls(brake=1.0)
            self.status = AutopilotStatus(
                now,
                self.mode,
                None,
                None,
                0.0,
                0.0,
                position.alt_rel_m,
                estimate.airspeed_mps,
                None,
                controls,
                in_air,
            )
            return controls
        if self._pending_mode is not None:
            mode, self._pending_mode = self._pending_mode, None
            self._enter(mode, now, "start" if self.status is None else "commanded", position)
        # the navigation runs in this update at nav_rate_hz, or when forced: the first
        # update, and after a mode change or a command that changes the mission, the
        # home or the guided point (``_nav_forced``)
        navigate = self._nav_forced or now + NAV_TIME_TOLERANCE_S >= self._next_nav_s
        if navigate:
            self._next_nav_s = (
                math.floor((now + NAV_TIME_TOLERANCE_S) * p.nav_rate_hz) + 1.0
            ) / p.nav_rate_hz
            target = self._navigate(estimate, position, in_air)
            self._nav_target = target
            self._nav_forced = False
        else:
            target = self._nav_target

        phase: str | None = None
        guide: GuidanceOutput | None
        takeoff = self._takeoff
        if takeoff is None and target is not None and target.kind is not _LAND:
            # the common case: a target flown by L1 (or the GPS-loss hold) and TECS
            failsafes = self.failsafes
            if failsafes.gps_hold is None:  # (not failsafes.holding_gps)
                self._hold_roll_rad = self._hold_heading_rad = None
                held = self._nav_guide
                if navigate or held is None or held[0] is not target:
                    held = self._nav_guide = (target, self._guide(target, estimate, position))
                guide = held[1]  # (the lateral acceleration held between navigations)
                bank = bank_for_lateral_accel_rad(guide.lateral_accel_mps2, estimate, p)
                alt_cmd = target.alt_rel_m
            else:
                guide, bank, alt_cmd = self._gps_hold(estimate, dt_s)
                phase = "gps-hold"
                self._nav_guide = None  # (L1 afresh after the hold)
            speed_cmd = self._airspeed_cmd()
            if p.min_alt_rel_m > 0.0 and self.mode in FLOOR_MODES:
                # no altitude below the floor is asked for; below it, climb first
                alt_cmd = max(alt_cmd, p.min_alt_rel_m + p.min_alt_margin_m)
                if failsafes.below_floor:
                    bank = 0.0
                    phase = "floor"
            # tecs_step, then attitude_step on its pitch and throttle
            tecs_out, self._tecs, controls, self._attitude = tecs_attitude_step(
                alt_cmd,
                speed_cmd,
                alt_rel,
                bank,
                estimate,
                self._tecs,
                self._attitude,
                p,
                dt_s,
            )
            pitch = tecs_out[0]  # (.pitch_rad)
        elif takeoff is not None:
            out = takeoff_step(takeoff, estimate, position, self._attitude, p, dt_s)
            self._attitude = out.attitude
            self._takeoff = out.state
            self._field_alt_rel_m = out.state.ground_alt_rel_m  # the runway, as measured
            controls, guide, bank, pitch = (
                out.controls,
                out.guidance,
                out.bank_cmd_rad,
                out.pitch_cmd_rad,
            )
            tecs_out, alt_cmd = None, out.state.alt_rel_m
            speed_cmd = estimate.airspeed_mps
            phase = out.state.phase.value
            if out.state.phase is TakeoffPhase.DONE:
                self._end_takeoff(now, position)
        elif target is not None and target.kind is NavKind.LAND:
            controls, guide, bank, pitch, alt_cmd, speed_cmd, tecs_out, phase = self._land(
                target, estimate, position, dt_s
            )
        else:  # stick modes (no target)
            controls, tecs_out, bank, pitch = self._stick_controls(estimate, dt_s)
            guide, alt_cmd, speed_cmd = None, position.alt_rel_m, estimate.airspeed_mps
        self.status = _new_tuple(
            AutopilotStatus,
            (
                now,
                self.mode,
                target,
                guide,
                bank,
                pitch,
                alt_cmd,
                speed_cmd,
                tecs_out,
                controls,
                in_air,
                phase,
            ),
        )
        return controls

    # --- navigation, at its own rate
    def _navigate(
        self, estimate: Estimate, position: NavPosition, in_air: bool
    ) -> NavTarget | None:
        """The navigation task: failsafe checks, the mode's target, mission progress.

        ArduPlane runs these in its 10 Hz ``navigate`` task (and the failsafe checks
        at 10 Hz or slower); between runs the target and L1's demand are held.
        """
        now = estimate.time_s
        self._check_failsafes(estimate, position, in_air)
        target: NavTarget | None = None
        if self.mode is Mode.AUTO:
            target = self._auto_target(now, position)
            self._start_auto_takeoff(target, estimate, position)
        elif self.mode in (Mode.RTL, Mode.LOITER, Mode.GUIDED, Mode.TAKEOFF):
            done = self.takeoff_alt_rel_m - TAKEOFF_ALT_TOLERANCE_M
            if self.mode is Mode.TAKEOFF and position.alt_rel_m >= done:
                self._enter(Mode.LOITER, now, "take-off altitude reached", position)
            target = self._mode_target
        return target

    # --- take-off, landing, failsafes
    def _on_ground(self, estimate: Estimate, position: NavPosition) -> bool:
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

    def _begin_takeoff(
        self,
        estimate: Estimate,
        position: NavPosition,
        alt_rel_m: float,
        pitch_rad: float | None,
        seq: int | None,
        why: str,
        toward_ne: tuple[float, float] | None = None,
    ) -> None:
        self._takeoff = start_takeoff(
            position, estimate, alt_rel_m, pitch_rad, self.params, toward_ne
        )
        self._takeoff_seq = seq
        heading = math.degrees(self._takeoff.line.heading_rad) % 360.0
        self.events.append(
            AutopilotEvent(
                estimate.time_s,
                "takeoff",
                f"runway take-off ({why}) on heading {heading:.0f} deg to {alt_rel_m:.0f} m",
                seq,
                {"alt_rel_m": alt_rel_m, "heading_rad": self._takeoff.line.heading_rad},
            )
        )

    def _end_takeoff(self, time_s: float, position: NavPosition, how: str = "done") -> None:
        self._takeoff = None
        self._nav_guide = None  # (L1 afresh on the climb's end)
        self._tecs = TecsState()  # the energy loops start from the climb being flown
        self.events.append(
            AutopilotEvent(
                time_s,
                "takeoff",
                f"take-off climb {how} at {position.alt_rel_m:.0f} m",
                self._takeoff_seq,
                {"alt_rel_m": position.alt_rel_m},
            )
        )

    def _start_auto_takeoff(
        self, target: NavTarget | None, estimate: Estimate, position: NavPosition
    ) -> None:
        """In AUTO on the ground: a runway take-off for a NAV_TAKEOFF or before any item."""
        if self._takeoff is not None:
            explicit = self._takeoff_seq is not None
            if explicit and (target is None or target.seq != self._takeoff_seq):
                self._end_takeoff(estimate.time_s, position)  # its NAV_TAKEOFF is done
            return
        if target is None or target.kind is NavKind.LAND or self.executor is None:
            return
        if target.seq == self._takeoff_seq or not self._on_ground(estimate, position):
            return
        item = self.executor.items[target.seq] if target.seq is not None else None
        if item is not None and item.command == Command.NAV_TAKEOFF:
            pitch = math.radians(item.param1) if item.param1 > 0.0 else None
            toward = None
            if item.lat_deg != 0.0 or item.lon_deg != 0.0:
                toward = self.executor.frame.to_ne(item.lat_deg, item.lon_deg)
            self._begin_takeoff(
                estimate, position, target.alt_rel_m, pitch, target.seq, "NAV_TAKEOFF", toward
            )
            return
        alt = self.takeoff_alt_rel_m
        if 0.0 < target.alt_rel_m < alt:
            alt = target.alt_rel_m
        self._begin_takeoff(estimate, position, alt, None, None, "AUTO from the ground")

    def _land(
        self, target: NavTarget, estimate: Estimate, position: NavPosition, dt_s: float
    ) -> tuple[Controls, GuidanceOutput | None, float, float, float, float, TecsOutput | None, str]:
        """One step of the landing of ``target`` (landing.py); disarms when stopped."""
        p, now = self.params, estimate.time_s
        if self._landing is None or self._landing_seq != target.seq:
            start = target.start_ne_m if target.start_ne_m is not None else position.ne
            approach_alt = max(self._current_alt_cmd(position), p.gear_height_m)
            field = p.gear_height_m if self._field_alt_rel_m is None else self._field_alt_rel_m
            self._landing = start_landing(
                start, target.target_ne_m, approach_alt, position.course_rad, field
            )
            self._landing_seq = target.seq
            self.events.append(AutopilotEvent(now, "landing", "landing: approach", target.seq))
        before = self._landing.phase
        out = landing_step(self._landing, estimate, position, self._attitude, self._tecs, p, dt_s)
        self._landing, self._attitude, self._tecs = out.state, out.attitude, out.tecs_state
        if out.state.phase is not before:
            numbers = {
                "alt_rel_m": position.alt_rel_m,
                "sink_mps": estimate.velocity_ned_mps[2],
                "airspeed_mps": estimate.airspeed_mps,
                "cross_track_m": out.state.line.cross_track_m(position.ne),
            }
            self.events.append(
                AutopilotEvent(
                    now, "landing", f"landing: {out.state.phase.value}", target.seq, numbers
                )
            )
        if out.state.phase is LandPhase.STOPPED and self.executor is not None:
            self.executor.land_complete(now, position)
            self._collect_mission_events()
            if self.executor.complete:
                self.landed = True
                self.disarm(now, force=True)
        return (
            out.controls,
            out.guidance,
            out.bank_cmd_rad,
            out.pitch_cmd_rad,
            out.alt_cmd_rel_m,
            out.airspeed_cmd_mps,
            out.tecs,
            out.state.phase.value,
        )

    def _check_failsafes(self, estimate: Estimate, position: NavPosition, in_air: bool) -> None:
        """Run the failsafe checks; carry out and report what they ask for."""
        p, failsafes = self.params, self.failsafes
        if (
            estimate.gps_ok
            and not failsafes.gps_lost
            and p.fs_gcs_enable == 0
            and p.min_alt_rel_m <= 0.0
            and p.fence_radius_m <= 0.0
        ):
            return  # nothing enabled can trigger (the common case: skip the checks)
        busy = self._takeoff is not None or self._landing is not None
        context = FailsafeContext(
            time_s=estimate.time_s,
            mode_name=self.mode.name,
            armed=self.armed,
            in_air=in_air,
            busy=busy,
            floor_modes=self.mode in FLOOR_MODES,
            last_gcs_heartbeat_s=self.last_gcs_heartbeat_s,
        )
        for action in self.failsafes.check(context, estimate, position):
            self._failsafe_event(estimate.time_s, action)
            if action.kind == "rtl" and self.mode is not Mode.RTL:
                self._enter(Mode.RTL, estimate.time_s, "failsafe", position)

    def _failsafe_event(self, time_s: float, action: FailsafeAction) -> None:
        self.events.append(AutopilotEvent(time_s, "failsafe", action.message, None, action.numbers))

    def _gps_hold(
        self, estimate: Estimate, dt_s: float
    ) -> tuple[GuidanceOutput | None, float, float]:
        """GPS lost: bank [rad] holding the heading, and the altitude [m] held.

        Without the GPS the estimator's roll comes from the accelerometer, which a
        coordinated turn fools (it reads "level" in a steady bank), and a wing
        leveller on it spirals. So the hold keeps its own roll: the estimate's roll
        at the loss, then the gyros' Euler roll rate integrated, pulled over
        GPS_HOLD_ROLL_TIME_S toward the bank of a coordinated turn at the measured
        yaw rate, atan(V r / g) (a turn coordinator's reference); and its own heading,
        a directional gyro (the estimator's magnetic heading is levelled with its
        drifting attitude: slaving the gyro to it over 30 s turned the aircraft 10 deg
        off; measured). The demand is the bank of a turn at r_cmd (the heading
        error turned out over
        HEADING_HOLD_TIME_CONSTANT_S, within GPS_HOLD_MAX_TURN_RATE_RADPS and
        takeoff_max_bank_rad), moved into the estimate's frame by the estimate's
        roll less the hold's. (Feeding the yaw rate back directly rings: r lags the
        bank by about a second; measured.)
        """
        assert self.failsafes.gps_hold is not None
        heading, alt = self.failsafes.gps_hold
        p_radps, q_radps, r_radps = estimate.rates_body_radps
        speed = max(estimate.airspeed_mps, MIN_CONTROL_AIRSPEED_MPS)
        g = STANDARD_GRAVITY_MPS2
        roll = estimate.roll_rad if self._hold_roll_rad is None else self._hold_roll_rad
        pitch = estimate.pitch_rad
        roll_rate = p_radps + (q_radps * math.sin(roll) + r_radps * math.cos(roll)) * math.tan(
            pitch
        )
        turn_bank = math.atan(speed * r_radps / g)
        roll += roll_rate * dt_s + min(dt_s / GPS_HOLD_ROLL_TIME_S, 1.0) * (turn_bank - roll)
        self._hold_roll_rad = roll
        # a directional gyro: the heading at the loss, then the Euler yaw rate integrated
        yaw = estimate.heading_rad if self._hold_heading_rad is None else self._hold_heading_rad
        yaw_rate = (q_radps * math.sin(roll) + r_radps * math.cos(roll)) / math.cos(pitch)
        self._hold_heading_rad = yaw = wrap_pi(yaw + yaw_rate * dt_s)
        error = wrap_pi(heading - yaw)
        rate_cmd = clip(
            error / HEADING_HOLD_TIME_CONSTANT_S,
            -GPS_HOLD_MAX_TURN_RATE_RADPS,
            GPS_HOLD_MAX_TURN_RATE_RADPS,
        )
        limit = self.params.takeoff_max_bank_rad
        wanted = clip(math.atan(speed * rate_cmd / g), -limit, limit)
        return None, wanted + (estimate.roll_rad - roll), alt

    # --- parts of the step
    def _make_executor(self, frame: LocalFrame) -> None:
        self.executor = self._new_executor(frame)

    def _new_executor(self, frame: LocalFrame) -> MissionExecutor:
        p = self.params
        return MissionExecutor(self.mission_items, frame, p.acceptance_radius_m, p.loiter_radius_m)

    @staticmethod
    def _position(estimate: Estimate, frame: LocalFrame) -> NavPosition:
        north, east = frame.to_ne(estimate.lat_deg, estimate.lon_deg)
        vn, ve, _ = estimate.velocity_ned_mps
        course = math.atan2(ve, vn) if math.hypot(vn, ve) > 1.0 else estimate.heading_rad
        return NavPosition(north, east, estimate.alt_msl_m - frame.alt_msl_m, course)

    def _airspeed_cmd(self) -> float:
        if self._airspeed_override_mps is not None:
            return self._airspeed_override_mps
        if self.executor is not None and self.executor.airspeed_cmd_mps is not None:
            return self.executor.airspeed_cmd_mps
        return self.params.cruise_airspeed_mps

    def _loiter_at(self, center_ne: tuple[float, float], alt_rel_m: float) -> NavTarget:
        return NavTarget(NavKind.LOITER, center_ne, alt_rel_m, radius_m=self.params.loiter_radius_m)

    def _enter(self, mode: Mode, time_s: float, reason: str, position: NavPosition) -> None:
        """Switch to ``mode`` and set up its target (a mode-change event)."""
        previous = self.mode
        alt_now = self._current_alt_cmd(position)
        self.mode = mode
        self._nav_forced = True  # (the new mode's target at this or the next update)
        self._nav_guide = None
        if self._takeoff is not None:
            reached = position.alt_rel_m >= self._takeoff.alt_rel_m - TAKEOFF_ALT_TOLERANCE_M
            self._end_takeoff(time_s, position, "done" if reached else f"ended by {mode.name}")
        self._takeoff = self._landing = None
        self._takeoff_seq = self._landing_seq = None
        if mode in STICK_MODES or previous in STICK_MODES:
            self._tecs = TecsState()  # start the energy loops afresh from the pitch flown
        if mode is Mode.RTL:
            alt = self.params.rtl_alt_rel_m if self.params.rtl_alt_rel_m is not None else alt_now
            self._mode_target = self._loiter_at((0.0, 0.0), alt)
        elif mode is Mode.LOITER:
            self._mode_target = self._loiter_at(position.ne, alt_now)
        elif mode is Mode.GUIDED:
            if self._guided is not None and self.home is not None:
                lat, lon, alt = self._guided
                self._mode_target = self._loiter_at(self.home.to_ne(lat, lon), alt)
            else:
                self._mode_target = self._loiter_at(position.ne, alt_now)
        elif mode is Mode.TAKEOFF:
            self._mode_target = NavTarget(
                NavKind.COURSE, position.ne, self.takeoff_alt_rel_m, course_rad=position.course_rad
            )
        else:
            self._mode_target = None
        estimate = self._last_estimate
        if mode is Mode.TAKEOFF and estimate is not None and self._on_ground(estimate, position):
            self._begin_takeoff(
                estimate, position, self.takeoff_alt_rel_m, None, None, "TAKEOFF mode"
            )
        change = mode.name if reason == "start" else f"{previous.name} -> {mode.name}"
        self.events.append(
            AutopilotEvent(
                time_s,
                "mode",
                f"mode {change} ({reason})",
                numbers={"mode": float(int(mode))},
            )
        )

    def _current_alt_cmd(self, position: NavPosition) -> float:
        """The altitude being held [m above home]: the last command, else the current."""
        if self.status is not None and self.status.target is not None:
            return self.status.alt_cmd_rel_m
        return position.alt_rel_m

    def _auto_target(self, time_s: float, position: NavPosition) -> NavTarget | None:
        """The mission's target; RTL at an RTL item or at the mission's end."""
        assert self.executor is not None
        target = self.executor.update(time_s, position)
        self._collect_mission_events()
        is_rtl = (
            target is not None
            and target.seq is not None
            and self.executor.items[target.seq].command == Command.NAV_RETURN_TO_LAUNCH
        )
        if target is None or is_rtl:
            reason = "mission RTL item" if is_rtl else "mission complete"
            self._enter(Mode.RTL, time_s, reason, position)
            return self._mode_target
        return target

    def _collect_mission_events(self) -> None:
        """The executor's new events as AutopilotEvents."""
        assert self.executor is not None
        for event in self.executor.events[self._mission_events_seen :]:
            self.events.append(
                AutopilotEvent(event.time_s, event.kind, event.message, event.seq, event.numbers)
            )
        self._mission_events_seen = len(self.executor.events)

    def _guide(
        self, target: NavTarget, estimate: Estimate, position: NavPosition
    ) -> GuidanceOutput:
        p = self.params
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
        far = 1.0e5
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

    def _stick_controls(
        self, estimate: Estimate, dt_s: float
    ) -> tuple[Controls, TecsOutput | None, float, float]:
        """MANUAL, STABILIZE and FBWA from the pilot's sticks."""
        p, stick = self.params, self.pilot
        throttle = p.trim_throttle if stick.throttle is None else stick.throttle
        if self.mode is Mode.MANUAL:
            controls = Controls(
                aileron=stick.roll, elevator=stick.pitch, rudder=stick.yaw, throttle=throttle
            )
            return controls, None, estimate.roll_rad, estimate.pitch_rad
        if self.mode is Mode.FBWA:
            bank = stick.roll * p.max_bank_rad
            pitch = stick.pitch * (p.pitch_max_rad if stick.pitch > 0.0 else -p.pitch_min_rad)
            controls, self._attitude = attitude_step(
                bank, pitch, throttle, estimate, self._attitude, p, dt_s
            )
            return controls, None, bank, pitch
        # STABILIZE: wings level and the nose on the horizon, the sticks added on top
        level, self._attitude = attitude_step(0.0, 0.0, throttle, estimate, self._attitude, p, dt_s)
        controls = Controls(
            aileron=clip(level.aileron + stick.roll, -1.0, 1.0),
            elevator=clip(level.elevator + stick.pitch, -1.0, 1.0),
            rudder=clip(level.rudder + stick.yaw, -1.0, 1.0),
            throttle=level.throttle,
        )
        return controls, None, 0.0, 0.0
