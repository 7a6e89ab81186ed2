"""PX4's MAVLink side for ``--px4 BUILD_DIR --mission FILE``: parameters, upload, sequence.

The steps of bridge.ardupilot.mission_link's driver, on PX4's offboard link (PX4
sends to UDP 14540 + N; we listen there and answer the sender), with PX4's
differences (docs/PROTOCOL.md section 1, README: PX4):

- parameters: the profile's QGC parameter file (missions/px4/<profile>.params) is
  set over MAVLink after boot (PARAM_SET, each echoed by PARAM_VALUE), since PX4
  drops PX4_PARAM_ environment values equal to its defaults and the airframe then
  overrides them; integers go byte-wise (PX4's PARAM_ENCODE_BYTEWISE);
- readiness: a real position (GLOBAL_POSITION_INT away from 0, 0: SDKs see NaN
  before it) and PX4's "Ready for takeoff" (or SYS_STATUS's pre-arm bit);
- the mission starts at seq 0 (no home item);
- the sequence: MANUAL for MANUAL_HOLD_S (so that its TECS starts at the field's
  altitude), TAKEOFF before arming, arm (repeated until armed), then AUTO.MISSION
  repeated until the HEARTBEAT shows it (PX4 refuses it until its mission_result
  is valid, a few seconds after the upload).
"""

import struct
import time
from pathlib import Path
from typing import Any

from bridge.ardupilot.mission_link import ARM_RETRY_S, ARM_TIMEOUT_S, MissionDriver
from bridge.mavlink.dialect import mavlink
from bridge.vehicle.mission_items import WireItem, from_mission_item
from bridge.vehicle.modes import (
    MODE_OF_PX4,
    PX4_MAIN_AUTO,
    PX4_MAIN_MANUAL,
    PX4_SUB_MISSION,
    PX4_SUB_TAKEOFF,
)

# PX4's custom modes: main mode in bits 16-23, sub mode in bits 24-31 (px4_custom_mode.h)
MAIN_MANUAL, MAIN_AUTO = PX4_MAIN_MANUAL, PX4_MAIN_AUTO
SUB_TAKEOFF, SUB_MISSION = PX4_SUB_TAKEOFF, PX4_SUB_MISSION
BYTE = 0xFF
MANUAL_HOLD_S = 1.5
PARAM_ATTEMPTS = 3
PARAM_TIMEOUT_S = 1.0
MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32 = 6, 9
READY_TEXT = "ready for takeoff"
NAV_OUTPUT_INTERVAL_US = 250_000  # NAV_CONTROLLER_OUTPUT at 4 Hz


def px4_mode(main: int, sub: int = 0) -> int:
    """HEARTBEAT.custom_mode of a PX4 main and sub mode."""
    return (main << 16) | (sub << 24)


def read_params(path: Path) -> list[tuple[str, float, int]]:
    """A QGC parameter file: (name, value, MAV_PARAM_TYPE) of each line."""
    params = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split("\t")
        params.append((fields[2], float(fields[3]), int(fields[4])))
    return params


class Px4MissionDriver(MissionDriver):
    """PX4 flown through a mission over MAVLink (module docstring)."""

    seq_offset = 0
    aspd_error_to_mps = 1.0  # PX4 sends NAV_CONTROLLER_OUTPUT.aspd_error in m/s

    def __init__(self, *args: Any, params: Path, **kwargs: Any) -> None:
        """As MissionDriver, with the QGC parameter file to set after boot."""
        super().__init__(*args, **kwargs)
        self.params = read_params(params)
        self._ready_text = False
        self._position = False

    def mode_name(self) -> str:
        """PX4's mode now, as ArduPlane names its equivalent (bridge.vehicle.modes)."""
        mode = self.state.mode
        if mode is None:
            return "-"
        known = MODE_OF_PX4.get(((mode >> 16) & BYTE, (mode >> 24) & BYTE))
        return known.name if known is not None else f"PX4 mode {mode:#x}"

    def _wait_ready(self) -> None:
        conn = self._conn  # the offboard link streams no NAV_CONTROLLER_OUTPUT unless asked
        conn.mav.command_long_send(
            conn.target_system, conn.target_component, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
            mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, NAV_OUTPUT_INTERVAL_US, 0, 0, 0, 0, 0,
        )  # fmt: skip
        self.state.phase = "setting parameters"
        for name, value, kind in self.params:
            self._set_param(name, value, kind)
        self.state.phase = "waiting for readiness"
        deadline = time.monotonic() + self.ready_timeout_s
        prearm = False
        while not ((self._ready_text or prearm) and self._position):
            message = self._wait(
                ("SYS_STATUS", "STATUSTEXT", "GLOBAL_POSITION_INT"), deadline, "readiness"
            )
            kind = message.get_type()
            if kind == "SYS_STATUS":
                prearm = bool(
                    message.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
                )
            elif kind == "STATUSTEXT" and READY_TEXT in message.text.lower():
                self._ready_text = True
            elif kind == "GLOBAL_POSITION_INT" and (message.lat or message.lon):
                self._position = True

    def _set_param(self, name: str, value: float, kind: int) -> None:
        conn = self._conn
        wire = value
        if kind == MAV_PARAM_TYPE_INT32:  # byte-wise: the int's bits in the float
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        for _ in range(PARAM_ATTEMPTS):
            conn.mav.param_set_send(
                conn.target_system, conn.target_component, name.encode(), wire, kind
            )
            deadline = time.monotonic() + PARAM_TIMEOUT_S
            while True:
                try:
                    message = self._wait(("PARAM_VALUE",), deadline, "")
                except TimeoutError:
                    break
                if message.param_id == name:
                    return
        raise RuntimeError(f"PX4 did not take parameter {name}")

    def _wire_items(self) -> list[WireItem]:
        """PX4's missions start at seq 0."""
        return [from_mission_item(k, item, 0) for k, item in enumerate(self.items)]

    def _mode(self, main: int, sub: int = 0) -> None:
        conn = self._conn
        conn.mav.command_long_send(
            conn.target_system, conn.target_component, mavlink.MAV_CMD_DO_SET_MODE, 0,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, 0, 0, 0, 0,
        )  # fmt: skip

    def _until(self, done: Any, action: Any, timeout_s: float, what: str) -> None:
        """``action()`` every ARM_RETRY_S until ``done()``; TimeoutError after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        next_try = 0.0
        while not done():
            now = time.monotonic()
            if now > deadline:
                raise TimeoutError(f"PX4: {what} not accepted (see its log and STATUSTEXT)")
            if now >= next_try:
                action()
                next_try = now + ARM_RETRY_S
            try:
                self._wait(("HEARTBEAT",), min(deadline, next_try), "")
            except TimeoutError:
                continue

    def _arm(self) -> None:
        conn = self._conn
        conn.mav.command_long_send(
            conn.target_system, conn.target_component,
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0,
        )  # fmt: skip

    def _start(self) -> None:
        self.state.phase = "arming"
        manual = px4_mode(MAIN_MANUAL)
        self._until(
            lambda: self.state.mode == manual, lambda: self._mode(MAIN_MANUAL), 20.0, "MANUAL"
        )
        hold_until = time.monotonic() + MANUAL_HOLD_S
        while time.monotonic() < hold_until:
            try:
                self._wait(("HEARTBEAT",), hold_until, "")
            except TimeoutError:
                break
        takeoff = px4_mode(MAIN_AUTO, SUB_TAKEOFF)
        self._until(
            lambda: self.state.mode == takeoff,
            lambda: self._mode(MAIN_AUTO, SUB_TAKEOFF),
            20.0,
            "TAKEOFF",
        )
        self._until(lambda: self.state.armed, self._arm, ARM_TIMEOUT_S, "arming")
        self.mission_started_at = time.monotonic()
        mission = px4_mode(MAIN_AUTO, SUB_MISSION)
        self._until(
            lambda: self.state.mode == mission,
            lambda: self._mode(MAIN_AUTO, SUB_MISSION),
            ARM_TIMEOUT_S,
            "the mission start",
        )
        self.state.phase = "flying"
