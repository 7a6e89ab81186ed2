"""``--record FILE.tlog``: every MAVLink frame in and out, plus the simulator's truth.

The file is a standard tlog (bridge/recording/tlog.py: 8-byte big-endian microseconds since
the Unix epoch + one raw MAVLink 2 frame per record), read by pymavlink's
mavlogdump.py, MAVExplorer and QGC. What it holds:

- The vehicle's frames, as the MAVLink vehicle hands them to ``record_frame``:
  what it sends (its system id, default 1) and what it receives (the ground
  stations' own ids). The direction is not stored: a tlog has no field for it; the
  source system tells it (bridge/recording/reader.py takes the system of the first
  heartbeat that is not a ground station's as the vehicle). A PX4 run
  (bridge/px4/run.py) records everything below but not yet PX4's own frames:
  bridge/px4/link.py has no frame hook.
- The simulator's frames, from system 1, component 51 (MAV_COMP_ID_USER27, the
  simulator side of bridge/px4/link.py):
  - STATUSTEXT ``SITL_CONFIG {json}`` first: what re-runs the physics (aircraft
    name and the SHA-256 of its numbers, environment, the start State as exact
    floats, dt, integrator, model switches, steady wind, turbulence, scheduled
    faults, sensors on or off, seed; bridge/record_format.config_to_json) and the
    record's own settings (``epoch_us``, ``truth_rate_hz``). Long texts are
    MAVLink 2 chunked STATUSTEXTs (one ``id``, ``chunk_seq`` 0, 1, ...; 50 bytes
    each, the last shorter).
  - STATUSTEXT ``SITL_MISSION {json}``: the autopilot's mission (items and home)
    at the start and whenever it changes.
  - STATUSTEXT ``SITL_EVENT {json}``: {"t_s", "source" ("world" | "autopilot" |
    "runner"), "kind", "message", "numbers"}; a fault also has "name", "value"
    and "scheduled" (false: injected by a ground station or MQTT while flying;
    the replay applies it again at its time). Touchdowns, crashes, mode changes,
    waypoints reached. The step that crashed (a runner stops without serving it)
    is recorded by ``close``.
  - HIL_ACTUATOR_CONTROLS, one per physics step: the controls applied over the
    step that starts at ``time_usec`` (simulated us), controls[0..4] = aileron,
    elevator, rudder, throttle, brake in the simulator's normalised units
    (float32; the runner flies float32-rounded controls, record_format.
    Controls.float32, so the record is exact), mode 0, flags 0.
  - At ``truth_rate_hz`` (default 50 Hz, on the step grid) the ground truth at
    ``time_usec``: HIL_STATE_QUATERNION (attitude, rates, lat/lon degE7, alt mm,
    velocity cm/s, airspeeds, acceleration) and LOCAL_POSITION_NED (the state's
    north/east [m] from the start and down = start altitude - altitude [m],
    float32: sub-millimetre over tens of km; velocities NED [m/s]).

Timestamps: a record's stamp is ``epoch_us`` + the simulated time [us] at which it
was written: a vehicle frame's, the world's time when the vehicle handed it over;
a step's HIL_ACTUATOR_CONTROLS, the step's end (its ``time_usec`` is the start);
a truth sample's, its own time. Stamps never go back. ``epoch_us`` is the
wall clock at the recorder's start (whole seconds) unless given (the golden
recording fixes it, so the same seed gives the same bytes); it is in the config,
so every stamp maps back to simulated time exactly. The messages' ``time_usec``
fields are simulated time too.

Size per simulated minute (measured): 1.18 MB at 250 Hz with 50 Hz truth (a
56-byte record per step, ~140 bytes per truth sample); 1.31 MB for ``sitl fly``
with the vehicle's telemetry to a ground station; 0.24 MB at 50 Hz with 10 Hz
truth (the golden recording, tests/golden/).

Cost: a few microseconds per step (the HIL_ACTUATOR_CONTROLS frame is packed by
hand; the truth, at its rate, through pymavlink).
"""

import json
import math
import re
import struct
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.px4.hil_messages import hil_state_quaternion
from bridge.recording.format import (
    CONFIG_PREFIX,
    EVENT_PREFIX,
    MAX_STATUSTEXT_ID,
    MISSION_PREFIX,
    SEVERITY_CRITICAL,
    SEVERITY_INFO,
    SEVERITY_NOTICE,
    SEVERITY_WARNING,
    SIM_COMPONENT_ID,
    SIM_SYSTEM_ID,
    US_PER_S,
    VEHICLE_SYSTEM_ID,
    config_to_json,
    text_chunks,
    time_us,
)
from bridge.recording.tlog import MAVLINK2_MAGIC, TlogWriter, mavlink_crc
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.status import AutopilotEvent
from sitl.cursor import EventCursor
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls, State
from sitl.model.truth import Truth
from sitl.sim.faults import ScheduledFault
from sitl.sim.world import Event, World, WorldConfig

DEFAULT_TRUTH_RATE_HZ = 50.0
# HIL_ACTUATOR_CONTROLS framed by hand: header (magic, len, incompat, compat, seq, sys,
# comp, 24-bit id), payload in wire order up to the five controls used, CRC-16/MCRF4XX
_HAC = mavlink.MAVLink_hil_actuator_controls_message
_HAC_HEADER = struct.Struct("<BBBBBBB3s")
_HAC_ID = _HAC.id.to_bytes(3, "little")
_HAC_PAYLOAD = struct.Struct("<QQ5f")  # time_usec, flags, controls[0..4] (the rest 0)
_CRC = struct.Struct("<H")
_FAULT_MESSAGE = re.compile(r"^fault (\S+) injected$")  # sitl.sim.world.World._apply's text
_FAULT_TIME_SLACK_S = 1e-9  # sitl.sim.faults.FaultSchedule.due's


def wall_clock_epoch_us() -> int:
    """Now, whole seconds, in microseconds since the Unix epoch."""
    return int(time.time()) * US_PER_S


class TlogRecorder:
    """Records a flight to a tlog (module docstring); a Service of the ``sitl fly`` runner.

    ``source``: the FlightLoop being flown (its config, mission and the truth at
    t = 0 are recorded at once) or, for a runner with its own loop (PX4), the
    WorldConfig it flies; that runner then calls ``record_world`` (or
    ``record_truth``) after every physics step. ``epoch_us`` None: the wall clock.
    ``extra``: more JSON fields for the config text (e.g. the command line).
    """

    def __init__(
        self,
        path: str | Path,
        source: FlightLoop | WorldConfig,
        *,
        epoch_us: int | None = None,
        truth_rate_hz: float = DEFAULT_TRUTH_RATE_HZ,
        extra: Mapping[str, Any] | None = None,
    ) -> None:
        """Create the file and write the config (and, for a loop, mission and first truth)."""
        if not (math.isfinite(truth_rate_hz) and truth_rate_hz > 0.0):
            raise ValueError(f"truth_rate_hz must be > 0, got {truth_rate_hz}")
        loop = source if isinstance(source, FlightLoop) else None
        config = loop.world.config if loop is not None else source
        assert isinstance(config, WorldConfig)
        self.config = config
        self.epoch_us = wall_clock_epoch_us() if epoch_us is None else int(epoch_us)
        self.truth_rate_hz = truth_rate_hz
        self._truth_interval_us = max(1, round(US_PER_S / truth_rate_hz))
        self._next_truth_us = 0
        self._dt_s = config.simulation.dt_s
        self._start = config.start
        self._home = LocalFrame(
            math.degrees(config.start.lat_rad), math.degrees(config.start.lon_rad)
        )
        self._writer = TlogWriter(path)
        self.path = self._writer.path
        self._mav = mavlink.MAVLink(None, srcSystem=SIM_SYSTEM_ID, srcComponent=SIM_COMPONENT_ID)
        self._text_id = 0
        self._now_us = 0  # simulated time [us] of the last recorded step
        # the clock that stamps the vehicle's frames (None: the last recorded step's)
        self._simulation = loop.world.simulation if loop is not None else None
        self._loop = loop
        self._steps_seen = 0  # physics steps of the world recorded
        self._pending_faults = sorted(config.faults, key=lambda f: f.time_s)
        self._world_events: EventCursor[Event] = EventCursor()
        self._autopilot_events: EventCursor[AutopilotEvent] = EventCursor()
        self._mission: Sequence[MissionItem] | None = None
        self.frames_out = 0
        self.frames_in = 0
        self.steps = 0
        settings = {
            "epoch_us": self.epoch_us,
            "truth_rate_hz": truth_rate_hz,
            "vehicle_sysid": VEHICLE_SYSTEM_ID,
            **(extra or {}),
        }
        self._text(CONFIG_PREFIX + config_to_json(config, settings), SEVERITY_NOTICE)
        if loop is not None:
            self._record_mission(loop)
            simulation = loop.world.simulation
            self._record_truth_now(simulation.truth(), simulation.state)

    # -- the Service protocol ---------------------------------------------------------

    def after_step(self, loop: FlightLoop) -> None:
        """Record the step just flown: controls, truth when due, events, a new mission."""
        self.record_world(loop.world, loop.controls)
        for event in self._autopilot_events.new(loop.autopilot.events):
            data = {
                "t_s": event.time_s,
                "source": "autopilot",
                "kind": event.kind,
                "message": event.message,
                "seq": event.seq,
                "numbers": _finite_numbers(event.numbers),
            }
            self._event(data, SEVERITY_INFO)
        if loop.autopilot.mission_items is not self._mission:
            self._record_mission(loop)

    def close(self) -> None:
        """Record a last step not seen yet (the one that crashed), flush and close.

        A runner stops at a crash without serving it; the loop's last step and the
        crash event are recorded here, so the replay ends in the same crash.
        Then the file is closed (a second call does nothing).
        """
        loop = self._loop
        if loop is not None and not self._writer.closed:
            self._loop = None
            if loop.world.simulation.steps != self._steps_seen:
                self.after_step(loop)
        self._writer.close()

    # -- what the MAVLink vehicle and other runners call --------------------------------

    def record_frame(self, frame: bytes, outgoing: bool) -> None:
        """One whole MAVLink frame the vehicle sent (``outgoing``) or received."""
        clock = self._simulation
        now_us = self._now_us if clock is None else time_us(clock.time_s)
        self._writer.write(bytes(frame), self.epoch_us + now_us)
        if outgoing:
            self.frames_out += 1
        else:
            self.frames_in += 1

    def record_world(self, world: World, controls: Controls) -> None:
        """After a physics step of ``world`` holding ``controls``: record it.

        The controls as HIL_ACTUATOR_CONTROLS at the step's start, the truth at the
        truth rate, and the world's new events (faults, touchdowns, a crash).
        """
        simulation = world.simulation
        if simulation.steps != self._steps_seen:  # (a second call after a step: events only)
            self._steps_seen = simulation.steps
            end_us = self._now_us = time_us(simulation.time_s)
            self._controls(time_us((simulation.steps - 1) * self._dt_s), controls)
            if end_us >= self._next_truth_us:
                self._record_truth_now(simulation.truth(), simulation.state)
        for event in self._world_events.new(world.events):
            self._world_event(world, event)

    def record_truth(
        self, time_s: float, truth: Truth, controls: Controls, state: State | None = None
    ) -> None:
        """After the physics step that ended at ``time_s`` [s]: its controls, and the truth.

        The primitive of ``record_world`` for a runner without a World at hand. The
        truth is written at the truth rate; ``state`` adds LOCAL_POSITION_NED (the
        replay then compares to the millimetre; without it, to degE7 and mm).
        """
        end_us = self._now_us = time_us(time_s)
        self._controls(time_us(time_s - self._dt_s), controls)
        if end_us >= self._next_truth_us:
            self._record_truth_now(truth, state)

    def record_event(
        self, time_s: float, kind: str, message: str, numbers: Mapping[str, float] | None = None
    ) -> None:
        """Any other event worth a line in the log (source "runner")."""
        data = {
            "t_s": time_s,
            "source": "runner",
            "kind": kind,
            "message": message,
            "numbers": _finite_numbers(numbers or {}),
        }
        self._event(data, SEVERITY_INFO)

    @property
    def bytes_written(self) -> int:
        """Size of the file so far [bytes]."""
        return self._writer.bytes_written

    # -- the simulator's frames ----------------------------------------------------------

    def _write(self, message: Any, stamp_us: int) -> None:
        self._writer.write(message.pack(self._mav), self.epoch_us + stamp_us)

    def _controls(self, start_us: int, controls: Controls) -> None:
        # by hand, one struct pack (pymavlink's message objects cost 6 us a frame): the
        # bytes pymavlink would make (tests/bridge/recording/test_tlog.py compares them)
        payload = (
            _HAC_PAYLOAD.pack(
                start_us,
                0,
                controls.aileron,
                controls.elevator,
                controls.rudder,
                controls.throttle,
                controls.brake,
            ).rstrip(b"\x00")
            or b"\x00"
        )  # MAVLink 2 strips trailing zeros (keeps one byte)
        mav = self._mav
        body = _HAC_HEADER.pack(
            MAVLINK2_MAGIC, len(payload), 0, 0, mav.seq, SIM_SYSTEM_ID, SIM_COMPONENT_ID, _HAC_ID
        )
        body += payload
        mav.seq = (mav.seq + 1) % 256
        crc = mavlink_crc(body[1:], _HAC.crc_extra)
        self._writer.write(body + _CRC.pack(crc), self.epoch_us + self._now_us)
        self.steps += 1

    def _record_truth_now(self, truth: Truth, state: State | None) -> None:
        stamp = time_us(truth.time_s)
        fields = hil_state_quaternion(truth)
        self._write(mavlink.MAVLink_hil_state_quaternion_message(**fields), stamp)
        if state is not None:
            vn, ve, vd = truth.velocity_ned_mps
            boot_ms = stamp // 1000  # LOCAL_POSITION_NED time_boot_ms [ms]
            down = self._start.alt_m - state.alt_m
            message = mavlink.MAVLink_local_position_ned_message(
                boot_ms, state.north_m, state.east_m, down, vn, ve, vd
            )
            self._write(message, stamp)
        self._next_truth_us = max(self._next_truth_us + self._truth_interval_us, stamp)

    def _text(self, text: str, severity: int) -> None:
        chunks = text_chunks(text)
        ident = 0
        if len(chunks) > 1:
            self._text_id = self._text_id % MAX_STATUSTEXT_ID + 1
            ident = self._text_id
        for seq, chunk in enumerate(chunks):
            self._write(
                mavlink.MAVLink_statustext_message(severity, chunk, ident, seq), self._now_us
            )

    def _event(self, data: Mapping[str, Any], severity: int) -> None:
        self._text(EVENT_PREFIX + json.dumps(data, separators=(",", ":")), severity)

    def _world_event(self, world: World, event: Event) -> None:
        data: dict[str, Any] = {
            "t_s": event.time_s,
            "source": "world",
            "kind": event.kind,
            "message": event.message,
            "numbers": _finite_numbers(event.numbers),
        }
        severity = SEVERITY_CRITICAL if event.kind == "crash" else SEVERITY_INFO
        if event.kind == "fault":
            severity = SEVERITY_WARNING
            data.update(self._fault_fields(world, event))
        self._event(data, severity)

    def _fault_fields(self, world: World, event: Event) -> dict[str, Any]:
        """name, value and scheduled of a fault event (the value an injection set)."""
        match = _FAULT_MESSAGE.match(event.message)
        name = match.group(1) if match else None
        for i, fault in enumerate(self._pending_faults):
            if fault.name == name and fault.time_s <= event.time_s + _FAULT_TIME_SLACK_S:
                del self._pending_faults[i]
                return {"name": name, "value": list(fault.value), "scheduled": True}
        value: list[float] = []
        if name == "wind":  # World.set_wind: a step change of the steady wind, now
            north, east, _ = world.wind.steady_ned_mps(event.time_s)
            speed = math.hypot(north, east)
            from_deg = math.degrees(math.atan2(-east, -north)) % 360.0
            value = [speed, from_deg]
        return {"name": name, "value": value, "scheduled": False}

    def _record_mission(self, loop: FlightLoop) -> None:
        pilot = loop.autopilot
        assert pilot.home is not None  # (a FlightLoop's autopilot has a home from the start)
        self._mission = pilot.mission_items
        data = {
            "t_s": loop.time_s,
            "home": asdict(pilot.home),
            "items": [asdict(item) for item in pilot.mission_items],
        }
        self._text(MISSION_PREFIX + json.dumps(data, separators=(",", ":")), SEVERITY_INFO)


def _finite_numbers(numbers: Mapping[str, float]) -> dict[str, float | None]:
    """JSON-safe numbers: NaN and infinity as null."""
    return {k: (float(v) if math.isfinite(v) else None) for k, v in numbers.items()}


def injected_fault(event: Mapping[str, Any]) -> ScheduledFault | None:
    """The fault to apply again for a recorded unscheduled fault event (None: not one)."""
    if event.get("kind") != "fault" or event.get("scheduled", True) or not event.get("name"):
        return None
    return ScheduledFault(str(event["name"]), float(event["t_s"]), tuple(event.get("value", ())))


def open_link_recording(
    path: str | None, config: WorldConfig, autopilot: str, say: Callable[[str], object]
) -> "TlogRecorder | None":
    """``--record`` of a link runner (PX4's, ArduPilot's): its recorder, None without one.

    The config records ``autopilot`` by name; ``say`` tells where it records.
    ValueError naming the path when the file cannot be created.
    """
    if path is None:
        return None
    try:
        recorder = TlogRecorder(path, config, extra={"autopilot": autopilot})
    except OSError as error:
        raise ValueError(f"--record {path}: {error.strerror or error}") from None
    say(f"sitl: recording to {path}")
    return recorder
