"""The built-in autopilot: an ``Estimate`` in, ``Controls`` out, in ArduPlane's modes.

One ``update(estimate, dt)`` is the recipe, written once (as ArduPlane's
``Plane::update`` calls its tasks):

    position in the home frame (navigation.py) -> [navigation: failsafe checks
    (failsafe.py) -> mode (mission executor, RTL, loiter, guided, take-off) ->
    target] -> fly one of: the runway take-off under way (runway.py), a landing
    (runway.py), the target by L1 guidance (or the GPS-loss hold, gps_hold.py) and
    TECS, the pilot's sticks (sticks.py) -> inner loops -> Controls

It is called at the loop rate (``params.loop_rate_hz``, ArduPlane's SCHED_LOOP_RATE,
50 Hz: the caller's schedule, sitl.autopilot.flight.loop) and runs the bracketed
navigation at ``params.nav_rate_hz`` (10 Hz, ArduPlane's ``navigate`` task) on
simulated time, holding the target and L1's lateral acceleration in between (the
bank is made from it every update, as ArduPlane's nav_roll_cd). A mode change or a
command that changes the mission, the home or the guided point runs the navigation
at the next update. Take-off and landing (their own steering) and the GPS-loss hold
run at the loop rate.

The modes (modes.py) keep ArduPlane's numbers. Stick modes read ``pilot``; with no
pilot, centred sticks and the trim throttle. AUTO flies the mission and returns to
launch at its end; RTL flies home and loiters at the RTL altitude; LOITER circles
where it was entered; GUIDED circles a point set by ``set_guided_target``; TAKEOFF
climbs on the course of its entry to ``takeoff_alt_rel_m`` and then loiters there
(the targets: navigation.py). On the ground a take-off is a runway take-off
(runway.py); stopped on the runway at the mission's end, the autopilot disarms.
What it did goes to ``status`` and ``events`` (status.py); each failsafe reports
an event of kind "failsafe".
"""

import math
from collections.abc import Sequence

from sitl.autopilot.control.attitude import AttitudeState, bank_for_lateral_accel_rad
from sitl.autopilot.control.guidance import GuidanceOutput
from sitl.autopilot.control.landing import LandPhase
from sitl.autopilot.control.takeoff import TakeoffPhase
from sitl.autopilot.control.tecs import TecsOutput, TecsState, tecs_attitude_step
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.failsafe import FailsafeAction, FailsafeContext, Failsafes
from sitl.autopilot.gps_hold import GpsLossHold
from sitl.autopilot.mission.executor import (
    TAKEOFF_ALT_TOLERANCE_M,
    Command,
    MissionEvent,
    MissionExecutor,
    MissionItem,
    NavKind,
    NavPosition,
    NavTarget,
)
from sitl.autopilot.modes import FLOOR_MODES, STICK_MODES, Mode, PilotInput
from sitl.autopilot.navigation import guide, loiter_at, mode_target, nav_position
from sitl.autopilot.params import AutopilotParams
from sitl.autopilot.runway import Runway
from sitl.autopilot.status import AutopilotEvent, AutopilotStatus
from sitl.autopilot.sticks import stick_controls
from sitl.cursor import EventCursor
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls

# Above this height over home [m] (or faster than the minimum airspeed) the vehicle
# counts as in the air: disarming is refused and EXTENDED_SYS_STATE says "in air".
IN_AIR_HEIGHT_M = 5.0
# ArduPlane's TKOFF_ALT default [m above home].
DEFAULT_TAKEOFF_ALT_REL_M = 50.0
# A navigation update is due this early [s] (the sum of the loop's periods drifts).
NAV_TIME_TOLERANCE_S = 1e-9
_LAND = NavKind.LAND
# A named tuple built from a tuple of all its fields (as the named tuple's own _make does).
_new_tuple = tuple.__new__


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
        self._mission_events = EventCursor[MissionEvent]()  # in the executor's events
        self._pending_mode: Mode | None = mode
        self._last_position: NavPosition | None = None
        self._last_estimate: Estimate | None = None
        self._runway = Runway(params)  # the take-off or landing under way
        self.landed = False  # stopped on the runway after a landing
        self.failsafes = Failsafes(params)
        self._gps_hold = GpsLossHold()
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
            self._mode_target = loiter_at(self.home.to_ne(lat_deg, lon_deg), alt_rel_m, self.params)

    def arm(self, time_s: float) -> str | None:
        """Arm (None) or say why not; arming in AUTO starts the mission at its current item."""
        if self.armed:
            return None
        self.armed = True
        self.landed = False
        self._runway.clear()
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
        self._mission_events = EventCursor[MissionEvent]()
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
        self._mission_events = EventCursor[MissionEvent]()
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
        self._mission_events = EventCursor[MissionEvent]()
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
        return nav_position(self._last_estimate, frame)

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
        position = nav_position(estimate, frame)
        self._last_position = position
        self._last_estimate = estimate
        in_air = position.alt_rel_m > IN_AIR_HEIGHT_M or estimate.airspeed_mps > p.min_airspeed_mps
        if self._pending_mode is not None:
            mode, self._pending_mode = self._pending_mode, None
            self._enter(mode, now, "start" if self.status is None else "commanded", position)
        if not self.armed:
            # disarmed: nothing moves, the mission waits (modes may still change)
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
        # fly: a runway take-off under way, else the target (a landing, or L1 and TECS),
        # else the sticks
        if self._runway.takeoff is not None:
            flown = self._takeoff_step(estimate, position, dt_s)
        elif target is None:
            flown = self._sticks(estimate, position, dt_s)
        elif target.kind is _LAND:
            flown = self._land(target, estimate, position, dt_s)
        else:
            flown = self._fly_target(target, estimate, position, navigate, dt_s)
        guide, bank, pitch, alt_cmd, speed_cmd, tecs_out, controls, phase = flown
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
        for event in self._mission_events.new(self.executor.events):
            self.events.append(
                AutopilotEvent(event.time_s, event.kind, event.message, event.seq, event.numbers)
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
        context = FailsafeContext(
            time_s=estimate.time_s,
            mode_name=self.mode.name,
            armed=self.armed,
            in_air=in_air,
            busy=self._runway.busy,
            floor_modes=self.mode in FLOOR_MODES,
            last_gcs_heartbeat_s=self.last_gcs_heartbeat_s,
        )
        for action in self.failsafes.check(context, estimate, position):
            self._failsafe_event(estimate.time_s, action)
            if action.kind == "rtl" and self.mode is not Mode.RTL:
                self._enter(Mode.RTL, estimate.time_s, "failsafe", position)

    def _failsafe_event(self, time_s: float, action: FailsafeAction) -> None:
        self.events.append(AutopilotEvent(time_s, "failsafe", action.message, None, action.numbers))

    # --- flying, at the loop rate: (guidance, bank [rad], pitch [rad], altitude [m above
    # home] and airspeed [m/s] demanded, TECS's output, controls, phase)
    def _fly_target(
        self,
        target: NavTarget,
        estimate: Estimate,
        position: NavPosition,
        navigate: bool,
        dt_s: float,
    ) -> "_Flown":
        """A target flown by L1 (or the GPS-loss hold) and TECS: the common case."""
        p, failsafes = self.params, self.failsafes
        phase: str | None = None
        guide_out: GuidanceOutput | None
        if failsafes.gps_hold is None:  # (not failsafes.holding_gps)
            self._gps_hold.reset()
            held = self._nav_guide
            if navigate or held is None or held[0] is not target:
                held = self._nav_guide = (target, guide(target, estimate, position, p))
            guide_out = held[1]  # (the lateral acceleration held between navigations)
            bank = bank_for_lateral_accel_rad(guide_out.lateral_accel_mps2, estimate, p)
            alt_cmd = target.alt_rel_m
        else:
            heading, alt_cmd = failsafes.gps_hold
            guide_out = None
            bank = self._gps_hold.bank_rad(heading, estimate, p.takeoff_max_bank_rad, dt_s)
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
            position.alt_rel_m,
            bank,
            estimate,
            self._tecs,
            self._attitude,
            p,
            dt_s,
        )
        pitch = tecs_out[0]  # (.pitch_rad)
        return guide_out, bank, pitch, alt_cmd, speed_cmd, tecs_out, controls, phase

    def _takeoff_step(self, estimate: Estimate, position: NavPosition, dt_s: float) -> "_Flown":
        """One step of the runway take-off under way (runway.py); its end at DONE."""
        out = self._runway.takeoff_step(estimate, position, self._attitude, dt_s)
        self._attitude = out.attitude
        if out.state.phase is TakeoffPhase.DONE:
            self._end_takeoff(estimate.time_s, position)
        return (
            out.guidance,
            out.bank_cmd_rad,
            out.pitch_cmd_rad,
            out.state.alt_rel_m,
            estimate.airspeed_mps,
            None,
            out.controls,
            out.state.phase.value,
        )

    def _land(
        self, target: NavTarget, estimate: Estimate, position: NavPosition, dt_s: float
    ) -> "_Flown":
        """One step of the landing of ``target`` (runway.py); disarms when stopped."""
        now = estimate.time_s
        out, events = self._runway.landing_step(
            target,
            estimate,
            position,
            self._attitude,
            self._tecs,
            self._current_alt_cmd(position),
            dt_s,
        )
        self._attitude, self._tecs = out.attitude, out.tecs_state
        self.events.extend(events)
        if out.state.phase is LandPhase.STOPPED and self.executor is not None:
            self.executor.land_complete(now, position)
            self._collect_mission_events()
            if self.executor.complete:
                self.landed = True
                self.disarm(now, force=True)
        return (
            out.guidance,
            out.bank_cmd_rad,
            out.pitch_cmd_rad,
            out.alt_cmd_rel_m,
            out.airspeed_cmd_mps,
            out.tecs,
            out.controls,
            out.state.phase.value,
        )

    def _sticks(self, estimate: Estimate, position: NavPosition, dt_s: float) -> "_Flown":
        """MANUAL, STABILIZE and FBWA from the pilot's sticks (sticks.py)."""
        controls, bank, pitch, self._attitude = stick_controls(
            self.mode, self.pilot, estimate, self._attitude, self.params, dt_s
        )
        return None, bank, pitch, position.alt_rel_m, estimate.airspeed_mps, None, controls, None

    # --- take-off sequencing (runway.py)
    def _start_auto_takeoff(
        self, target: NavTarget | None, estimate: Estimate, position: NavPosition
    ) -> None:
        """In AUTO on the ground: a runway take-off for a NAV_TAKEOFF or before any item."""
        runway = self._runway
        if runway.takeoff is not None:
            explicit = runway.takeoff_seq is not None
            if explicit and (target is None or target.seq != runway.takeoff_seq):
                self._end_takeoff(estimate.time_s, position)  # its NAV_TAKEOFF is done
            return
        if self.executor is None:
            return
        event = runway.auto_takeoff(
            target, estimate, position, self.executor, self.takeoff_alt_rel_m
        )
        if event is not None:
            self.events.append(event)

    def _end_takeoff(self, time_s: float, position: NavPosition, how: str = "done") -> None:
        self.events.append(self._runway.end_takeoff(time_s, position, how))
        self._nav_guide = None  # (L1 afresh on the climb's end)
        self._tecs = TecsState()  # the energy loops start from the climb being flown

    # --- parts of the step
    def _make_executor(self, frame: LocalFrame) -> None:
        self.executor = self._new_executor(frame)

    def _new_executor(self, frame: LocalFrame) -> MissionExecutor:
        p = self.params
        return MissionExecutor(self.mission_items, frame, p.acceptance_radius_m, p.loiter_radius_m)

    def _airspeed_cmd(self) -> float:
        if self._airspeed_override_mps is not None:
            return self._airspeed_override_mps
        if self.executor is not None and self.executor.airspeed_cmd_mps is not None:
            return self.executor.airspeed_cmd_mps
        return self.params.cruise_airspeed_mps

    def _enter(self, mode: Mode, time_s: float, reason: str, position: NavPosition) -> None:
        """Switch to ``mode`` and set up its target (a mode-change event)."""
        previous = self.mode
        alt_now = self._current_alt_cmd(position)
        self.mode = mode
        self._nav_forced = True  # (the new mode's target at this or the next update)
        self._nav_guide = None
        runway = self._runway
        if runway.takeoff is not None:
            reached = position.alt_rel_m >= runway.takeoff.alt_rel_m - TAKEOFF_ALT_TOLERANCE_M
            self._end_takeoff(time_s, position, "done" if reached else f"ended by {mode.name}")
        runway.clear()
        if mode in STICK_MODES or previous in STICK_MODES:
            self._tecs = TecsState()  # start the energy loops afresh from the pitch flown
        self._mode_target = mode_target(
            mode, position, alt_now, self.home, self._guided, self.takeoff_alt_rel_m, self.params
        )
        estimate = self._last_estimate
        if mode is Mode.TAKEOFF and estimate is not None and runway.on_ground(estimate, position):
            self.events.append(
                runway.begin_takeoff(
                    estimate, position, self.takeoff_alt_rel_m, None, None, "TAKEOFF mode"
                )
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


# What one step of flying gives (the fields of AutopilotStatus from ``guidance`` to
# ``controls``, then ``phase``).
_Flown = tuple[
    GuidanceOutput | None, float, float, float, float, TecsOutput | None, Controls, str | None
]
