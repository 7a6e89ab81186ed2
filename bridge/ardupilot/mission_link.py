"""ArduPilot's MAVLink side for ``--ardupilot BIN --mission FILE``: upload, AUTO, arm, watch.

A thread with a pymavlink connection to ArduPilot's SERIAL0 (TCP 5760 + 10 N). In
order (docs/PROTOCOL.md section 6):

1. connect (ArduPilot listens once booted: retried until ``ready_timeout_s``) and
   take its HEARTBEAT; ask for its streams (REQUEST_DATA_STREAM, all, 4 Hz);
2. readiness: SYS_STATUS says the pre-arm checks pass (MAV_SYS_STATUS_PREARM_CHECK
   healthy) and GPS_RAW_INT has a 3D fix: its EKF uses GPS;
3. upload: MISSION_COUNT, each MISSION_REQUEST(_INT) answered with the item
   (seq 0 is home in ArduPilot's missions), until MISSION_ACK (accepted);
4. AUTO (DO_SET_MODE, ArduPlane's custom mode 10), then arm (COMMAND_LONG 400)
   repeated until the HEARTBEAT says armed: arming in AUTO starts the mission;
5. watch: MISSION_ITEM_REACHED, MISSION_CURRENT, HEARTBEAT (mode, armed),
   NAV_CONTROLLER_OUTPUT (its altitude, airspeed and cross-track errors), STATUSTEXT.

``finished`` is set when the last expected item was reached, or on an error
(``error`` says which). The runner's thread reads ``state``; only this thread
touches the connection.
"""

import math
import os
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.vehicle.mission_items import WireItem, from_mission_item, home_item
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.geodesy import LocalFrame

GCS_SYSTEM_ID, GCS_COMPONENT_ID = 245, 190  # a ground station's ids (not MAVProxy's 255)
ARDUPLANE_AUTO = int(Mode.AUTO)  # ArduPlane custom_mode AUTO (docs/PROTOCOL.md section 2)
STREAM_RATE_HZ = 4
MISSION_TIMEOUT_S = 5.0  # per upload attempt
UPLOAD_ATTEMPTS = 3
ARM_RETRY_S = 2.0
ARM_TIMEOUT_S = 60.0
CONNECT_RETRY_S = 0.5
GCS_HEARTBEAT_S = 1.0
# NAV_CONTROLLER_OUTPUT.aspd_error from ArduPlane is in cm/s ("incorrect units; see
# PR#7933", ArduPlane/GCS_MAVLink_Plane.cpp)
ARDUPLANE_ASPD_ERROR_TO_MPS = 0.01


@dataclass
class DriverState:
    """What the autopilot says (read by the runner: plain values, replaced whole)."""

    phase: str = "starting"
    mode: int | None = None
    armed: bool = False
    current_seq: int | None = None  # ArduPilot's seq (file index + 1)
    reached: list[int] = field(default_factory=list)  # file indexes, in order, once each
    texts: list[str] = field(default_factory=list)
    alt_errors_m: list[float] = field(default_factory=list)
    airspeed_errors_mps: list[float] = field(default_factory=list)
    xtrack_errors_m: list[float] = field(default_factory=list)


class MissionDriver(threading.Thread):
    """ArduPilot flown through a mission over MAVLink (module docstring)."""

    seq_offset = 1  # ArduPilot's mission seq of the file's first item (seq 0 is home)
    aspd_error_to_mps = ARDUPLANE_ASPD_ERROR_TO_MPS  # NAV_CONTROLLER_OUTPUT.aspd_error's unit

    def __init__(
        self,
        url: str,
        items: Sequence[MissionItem],
        home: LocalFrame,
        expected: Sequence[int],
        ready_timeout_s: float,
    ) -> None:
        """``url``: pymavlink's (``tcp:127.0.0.1:5760``); ``expected``: items to reach."""
        super().__init__(name="ardupilot-mission", daemon=True)
        self.url = url
        self.items = tuple(items)
        self.home = home
        self.expected = tuple(expected)
        self.ready_timeout_s = ready_timeout_s
        self.state = DriverState()
        self.finished = threading.Event()
        self.error: str | None = None
        self._stop_requested = threading.Event()
        self._conn: Any = None
        self._next_heartbeat = 0.0
        self.mission_started_at: float | None = None  # time.monotonic() of the arming

    def mode_name(self) -> str:
        """The autopilot's mode now, by ArduPlane's names."""
        mode = self.state.mode
        if mode is None:
            return "-"
        return Mode(mode).name if mode in Mode._value2member_map_ else f"mode {mode}"

    def stop(self) -> None:
        """Ask the thread to end (it closes its connection)."""
        self._stop_requested.set()

    # -- the thread -------------------------------------------------------------------
    def run(self) -> None:
        """Steps 1-5 of the module docstring; any failure ends in ``error``."""
        try:
            self._connect()
            self._wait_ready()
            self._upload()
            self._start()
            self._watch()
        except _StoppedError:
            pass
        except (OSError, TimeoutError, RuntimeError) as error:
            self.error = str(error)
        finally:
            if self._conn is not None:
                self._conn.close()
            self.finished.set()

    def _connect(self) -> None:
        from pymavlink import mavutil

        os.environ.setdefault("MAVLINK20", "1")
        self.state.phase = "connecting"
        deadline = time.monotonic() + self.ready_timeout_s
        while True:
            self._check_stop()
            try:
                self._conn = mavutil.mavlink_connection(
                    self.url,
                    source_system=GCS_SYSTEM_ID,
                    source_component=GCS_COMPONENT_ID,
                    dialect="ardupilotmega",
                    autoreconnect=False,
                )
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"ArduPilot's MAVLink ({self.url}) did not open") from None
                time.sleep(CONNECT_RETRY_S)
        heartbeat = self._wait(("HEARTBEAT",), deadline, "ArduPilot's first HEARTBEAT")
        self._conn.target_system = heartbeat.get_srcSystem()
        self._conn.target_component = heartbeat.get_srcComponent()
        self._conn.mav.request_data_stream_send(
            self._conn.target_system,
            self._conn.target_component,
            mavlink.MAV_DATA_STREAM_ALL,
            STREAM_RATE_HZ,
            1,
        )

    def _wait_ready(self) -> None:
        self.state.phase = "waiting for readiness"
        deadline = time.monotonic() + self.ready_timeout_s
        prearm = fix = False
        while not (prearm and fix):
            message = self._wait(("SYS_STATUS", "GPS_RAW_INT"), deadline, "readiness")
            if message.get_type() == "SYS_STATUS":
                bit = mavlink.MAV_SYS_STATUS_PREARM_CHECK
                prearm = bool(message.onboard_control_sensors_health & bit)
            else:
                fix = message.fix_type >= mavlink.GPS_FIX_TYPE_3D_FIX

    def _upload(self) -> None:
        self.state.phase = "uploading"
        wire = self._wire_items()
        conn = self._conn
        for _ in range(UPLOAD_ATTEMPTS):
            conn.mav.mission_count_send(
                conn.target_system,
                conn.target_component,
                len(wire),
                mavlink.MAV_MISSION_TYPE_MISSION,
            )
            deadline = time.monotonic() + MISSION_TIMEOUT_S
            while True:
                try:
                    message = self._wait(
                        ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), deadline, ""
                    )
                except TimeoutError:
                    break  # (again from the count)
                if message.get_type() == "MISSION_ACK":
                    if message.type == mavlink.MAV_MISSION_ACCEPTED:
                        return
                    raise RuntimeError(
                        f"ArduPilot refused the mission (MISSION_ACK {message.type})"
                    )
                if 0 <= message.seq < len(wire):
                    self._send_item(wire[message.seq])
                deadline = time.monotonic() + MISSION_TIMEOUT_S
        raise TimeoutError("the mission upload was not acknowledged")

    def _wire_items(self) -> list[WireItem]:
        """The mission as sent: home at seq 0, then the file's items."""
        return [home_item(self.home)] + [
            from_mission_item(k + 1, item, 1) for k, item in enumerate(self.items)
        ]

    def _send_item(self, item: WireItem) -> None:
        conn = self._conn
        conn.mav.send(item.message((conn.target_system, conn.target_component), as_int=True))

    def _start(self) -> None:
        self.state.phase = "arming"
        conn = self._conn
        conn.mav.command_long_send(
            conn.target_system, conn.target_component, mavlink.MAV_CMD_DO_SET_MODE, 0,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUPLANE_AUTO, 0, 0, 0, 0, 0,
        )  # fmt: skip
        deadline = time.monotonic() + ARM_TIMEOUT_S
        next_try = 0.0
        while not self.state.armed or self.state.mode != ARDUPLANE_AUTO:
            now = time.monotonic()
            if now > deadline:
                raise TimeoutError("ArduPilot did not arm in AUTO (see its log and STATUSTEXT)")
            if now >= next_try:
                if self.state.mode != ARDUPLANE_AUTO:
                    conn.mav.command_long_send(
                        conn.target_system, conn.target_component, mavlink.MAV_CMD_DO_SET_MODE,
                        0, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUPLANE_AUTO,
                        0, 0, 0, 0, 0,
                    )  # fmt: skip
                conn.mav.command_long_send(
                    conn.target_system, conn.target_component,
                    mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0,
                )  # fmt: skip
                next_try = now + ARM_RETRY_S
            try:
                self._wait(("HEARTBEAT",), min(deadline, next_try), "")
            except TimeoutError:
                continue
        self.mission_started_at = time.monotonic()
        self.state.phase = "flying"

    def _watch(self) -> None:
        last = self.expected[-1] if self.expected else None
        while last is None or last not in self.state.reached:
            try:
                self._wait(("HEARTBEAT",), time.monotonic() + 1.0, "")
            except TimeoutError:
                continue
        self.state.phase = "done"

    # -- receiving --------------------------------------------------------------------
    def _wait(self, types: tuple[str, ...], deadline: float, what: str) -> Any:
        """The next message of ``types`` before ``deadline``; every message is noted.

        A ground station's HEARTBEAT goes out once a second meanwhile.
        """
        while True:
            self._check_stop()
            now = time.monotonic()
            if now >= self._next_heartbeat:
                self._next_heartbeat = now + GCS_HEARTBEAT_S
                self._conn.mav.heartbeat_send(
                    mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
                )
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise TimeoutError(f"no {what} from ArduPilot" if what else "timeout")
            message = self._conn.recv_match(blocking=True, timeout=min(remaining, 0.25))
            if message is None:
                continue
            self._note(message)
            if message.get_type() in types:
                return message

    def _note(self, message: Any) -> None:
        kind = message.get_type()
        state = self.state
        if kind == "HEARTBEAT" and message.get_srcComponent() == 1:
            state.mode = message.custom_mode
            state.armed = bool(message.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "MISSION_ITEM_REACHED":
            index = message.seq - self.seq_offset
            if 0 <= index < len(self.items) and index not in state.reached:
                state.reached = [*state.reached, index]
        elif kind == "MISSION_CURRENT":
            state.current_seq = message.seq
        elif kind == "STATUSTEXT":
            state.texts = [*state.texts, message.text]
        elif kind == "NAV_CONTROLLER_OUTPUT" and state.phase == "flying" and state.reached:
            # (from the first item reached on: the take-off's roll and climb are no error)
            for values, value in (
                (state.alt_errors_m, message.alt_error),
                (state.airspeed_errors_mps, message.aspd_error * self.aspd_error_to_mps),
                (state.xtrack_errors_m, message.xtrack_error),
            ):
                if math.isfinite(value):
                    values.append(float(value))

    def _check_stop(self) -> None:
        if self._stop_requested.is_set():
            raise _StoppedError


class _StoppedError(Exception):
    """The runner asked the thread to end."""
