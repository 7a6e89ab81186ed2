"""The vehicle's commands (COMMAND_LONG and COMMAND_INT): what each does, its MAV_RESULT.

``VehicleCommands(host).execute(peer, command, params, frame, is_int)`` carries out
one command on the host's flight loop and returns the MAV_RESULT to acknowledge with
(``ACK_SENT`` when it acknowledged already, before the message it answers with, as
PX4 does). The host (bridge.vehicle.vehicle.MavlinkVehicle) owns the links: it sends, builds
telemetry and keeps the message intervals; this module decides. Positions in
commands are degrees (COMMAND_LONG) or degE7 (COMMAND_INT) and metres above mean sea
level, or above home in the GLOBAL_RELATIVE_ALT frames; NaN keeps the current value.
"""

import math
from typing import Any, Protocol

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Peer
from bridge.vehicle.mission_items import MAX_ALTITUDE_M
from bridge.vehicle.mission_protocol import MissionProtocol
from bridge.vehicle.modes import Identity, decode_mode
from bridge.vehicle.telemetry import ready_to_arm
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import Command
from sitl.autopilot.modes import Mode

M = mavlink
UINT16_MAX = 65535
# Arm/disarm force magic numbers in param2: MAVSDK and ArduPilot's, and MAVProxy's.
FORCE_ARM_MAGIC = (21196.0, 2989.0)
COMMAND_FRAMES_RELATIVE = frozenset(
    {M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
)
ACK_SENT = -1  # a command handler that acknowledged already (before its message)


def is_message_id(value: float) -> bool:
    """A command parameter that can be a message id (MESSAGE_INTERVAL carries a uint16)."""
    return math.isfinite(value) and 0 <= value <= UINT16_MAX


class CommandHost(Protocol):
    """What the commands need of the vehicle (bridge.vehicle.vehicle.MavlinkVehicle)."""

    loop: FlightLoop | None
    missions: MissionProtocol
    identity: Identity

    def text(self, severity: int, text: str) -> None:
        """STATUSTEXT to every peer."""

    def ack(self, peer: Peer, command: int, result: int) -> None:
        """COMMAND_ACK to ``peer``."""

    def reply(self, peer: Peer | None, message: Any, record: bool = True) -> None:
        """Send ``message`` to ``peer`` (None: every peer)."""

    def build(self, msg_id: int, loop: FlightLoop) -> Any:
        """The telemetry message ``msg_id`` now, or None."""

    def autopilot_version(self) -> Any:
        """AUTOPILOT_VERSION."""

    def set_interval(self, peer: Peer, msg_id_f: float, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL for ``peer``; its MAV_RESULT."""

    def get_interval(self, peer: Peer, msg_id_f: float) -> int:
        """MAV_CMD_GET_MESSAGE_INTERVAL (acknowledges and answers); ACK_SENT."""

    def mission_current_changed(self) -> None:
        """MISSION_CURRENT at the next tick."""

    def set_current(self, index: int) -> None:
        """Make mission item ``index`` the current one (ValueError if it cannot be)."""

    def guided(self, lat: float, lon: float, alt_rel: float) -> None:
        """GUIDED to (lat, lon [deg], alt above home [m])."""


class VehicleCommands:
    """The commands of the module docstring, carried out on ``host.loop``."""

    def __init__(self, host: CommandHost) -> None:
        """Commands for ``host``."""
        self.host = host

    def execute(self, peer: Peer, command: int, p: list[float], frame: int, is_int: bool) -> int:
        """Carry out ``command`` (params ``p``, 7 of them); its MAV_RESULT or ACK_SENT."""
        loop = self.host.loop
        assert loop is not None
        ap = loop.autopilot
        if command == M.MAV_CMD_COMPONENT_ARM_DISARM:
            return self.arm(p[0], p[1])
        if command == M.MAV_CMD_DO_SET_MODE:
            return self.set_mode(decode_mode(self.host.identity, p[0], p[1], p[2]))
        if command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self.set_mode(Mode.RTL)
        if command == M.MAV_CMD_NAV_LOITER_UNLIM:
            return self.set_mode(Mode.LOITER)
        if command == M.MAV_CMD_NAV_TAKEOFF:
            alt = p[6] if is_int and frame in COMMAND_FRAMES_RELATIVE else math.nan
            if not is_int and math.isfinite(p[6]) and p[6] > 0.0:
                alt = p[6]  # COMMAND_LONG: ArduPlane reads param7 as metres above home
            if math.isfinite(alt) and alt > 0.0:
                ap.takeoff_alt_rel_m = alt
            return self.set_mode(Mode.TAKEOFF)
        if command in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_DO_LAND_START):
            return self.land()
        if command == M.MAV_CMD_MISSION_START:
            if self.host.missions.total == 0:
                return M.MAV_RESULT_DENIED
            first = int(p[0]) if math.isfinite(p[0]) and p[0] > 0 else None
            if first is not None and self.host.missions.set_current_wire(first) is not None:
                return M.MAV_RESULT_DENIED
            return self.set_mode(Mode.AUTO)
        if command == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            if not math.isfinite(p[0]) or p[0] < 0:
                return M.MAV_RESULT_DENIED
            failed = self.host.missions.set_current_wire(int(p[0]))
            self.host.mission_current_changed()  # echo MISSION_CURRENT at once
            return M.MAV_RESULT_DENIED if failed else M.MAV_RESULT_ACCEPTED
        if command == M.MAV_CMD_DO_CHANGE_SPEED:
            return self.change_speed(p[1])
        if command == M.MAV_CMD_DO_REPOSITION:
            return self.reposition(p, frame, is_int)
        if command == M.MAV_CMD_DO_SET_HOME:
            return self.set_home(p, frame, is_int)
        if command in (M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_GET_HOME_POSITION):
            asked = command == M.MAV_CMD_REQUEST_MESSAGE
            if asked and not is_message_id(p[0]):
                return M.MAV_RESULT_DENIED
            msg_id = int(p[0]) if asked else M.MAVLINK_MSG_ID_HOME_POSITION
            message = self.host.build(msg_id, loop)
            if message is None:
                return M.MAV_RESULT_UNSUPPORTED
            self.host.ack(peer, command, M.MAV_RESULT_ACCEPTED)
            self.host.reply(peer, message)
            return ACK_SENT  # (acknowledged before the message, as PX4 does)
        if command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self.host.ack(peer, command, M.MAV_RESULT_ACCEPTED)
            self.host.reply(peer, self.host.autopilot_version())
            return ACK_SENT
        if command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self.host.set_interval(peer, p[0], p[1])
        if command == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            return self.host.get_interval(peer, p[0])
        return M.MAV_RESULT_UNSUPPORTED

    def arm(self, arm: float, magic: float) -> int:
        loop = self.host.loop
        assert loop is not None
        ap = loop.autopilot
        force = magic in FORCE_ARM_MAGIC
        if arm == 1.0:
            if not force and not ready_to_arm(loop):
                self.host.text(M.MAV_SEVERITY_CRITICAL, "Arm: not ready (no position estimate yet)")
                return M.MAV_RESULT_FAILED
            reason = ap.arm(loop.time_s)
        elif arm == 0.0:
            reason = ap.disarm(loop.time_s, force=force)
        else:
            return M.MAV_RESULT_DENIED
        if reason is not None:
            self.host.text(M.MAV_SEVERITY_CRITICAL, f"{'Arm' if arm else 'Disarm'}: {reason}")
            return M.MAV_RESULT_FAILED
        return M.MAV_RESULT_ACCEPTED

    def set_mode(self, mode: Mode | None) -> int:
        loop = self.host.loop
        assert loop is not None
        if mode is None:
            return M.MAV_RESULT_DENIED
        if mode is Mode.AUTO and self.host.missions.total == 0:
            self.host.text(M.MAV_SEVERITY_WARNING, "AUTO refused: no mission")
            return M.MAV_RESULT_DENIED
        if loop.autopilot.mode is not mode:
            loop.autopilot.set_mode(mode, loop.time_s)
        return M.MAV_RESULT_ACCEPTED

    def land(self) -> int:
        """Land as ArduPlane does on DO_LAND_START: fly the mission's landing (NAV_LAND)."""
        loop = self.host.loop
        assert loop is not None
        items = loop.autopilot.mission_items
        landing = [i for i, item in enumerate(items) if item.command == Command.NAV_LAND]
        if not landing:
            self.host.text(M.MAV_SEVERITY_WARNING, "Land refused: no NAV_LAND in the mission")
            return M.MAV_RESULT_DENIED
        result = self.set_mode(Mode.AUTO)
        if result != M.MAV_RESULT_ACCEPTED:
            return result
        try:
            self.host.set_current(landing[0])
        except ValueError as exc:
            self.host.text(M.MAV_SEVERITY_WARNING, f"Land refused: {exc}")
            return M.MAV_RESULT_FAILED
        return M.MAV_RESULT_ACCEPTED

    def change_speed(self, speed: float) -> int:
        loop = self.host.loop
        assert loop is not None
        p = loop.autopilot.params
        if not math.isfinite(speed) or speed == -1.0:
            return M.MAV_RESULT_ACCEPTED  # -1: no change
        refusal = p.airspeed_refusal(speed)
        if refusal is not None:
            self.host.text(M.MAV_SEVERITY_WARNING, f"Change speed refused: {refusal}")
            return M.MAV_RESULT_DENIED
        loop.autopilot.set_airspeed(speed)
        return M.MAV_RESULT_ACCEPTED

    def position(
        self, p: list[float], frame: int, is_int: bool
    ) -> tuple[float, float, float] | None:
        """(lat, lon [deg], alt above home [m]) of a command's x/y/z (NaN: keep), or None."""
        loop = self.host.loop
        assert loop is not None
        home = loop.autopilot.home
        if home is None:
            return None
        lat = p[4] / 1.0e7 if is_int else p[4]
        lon = p[5] / 1.0e7 if is_int else p[5]
        if is_int and (p[4] == 0 and p[5] == 0):
            lat = lon = math.nan
        if math.isfinite(lat) and not -90.0 <= lat <= 90.0:
            return None
        if math.isfinite(lon) and not -180.0 <= lon <= 180.0:
            return None
        e = loop.estimate
        lat = lat if math.isfinite(lat) else e.lat_deg
        lon = lon if math.isfinite(lon) else e.lon_deg
        alt = p[6]
        if not math.isfinite(alt):
            alt_rel = e.alt_msl_m - home.alt_msl_m
        elif is_int and frame in COMMAND_FRAMES_RELATIVE:
            alt_rel = alt
        else:
            alt_rel = alt - home.alt_msl_m
        if abs(alt_rel) > MAX_ALTITUDE_M:
            return None
        return lat, lon, alt_rel

    def reposition(self, p: list[float], frame: int, is_int: bool) -> int:
        target = self.position(p, frame, is_int)
        if target is None:
            return M.MAV_RESULT_DENIED
        self.host.guided(*target)
        return M.MAV_RESULT_ACCEPTED

    def set_home(self, p: list[float], frame: int, is_int: bool) -> int:
        loop = self.host.loop
        assert loop is not None
        e = loop.estimate
        if p[0] == 1.0:
            loop.autopilot.set_home(e.lat_deg, e.lon_deg, e.alt_msl_m, loop.time_s)
            return M.MAV_RESULT_ACCEPTED
        home = loop.autopilot.home
        target = self.position(p, frame, is_int)
        if target is None or home is None:
            return M.MAV_RESULT_DENIED
        lat, lon, alt_rel = target
        loop.autopilot.set_home(lat, lon, home.alt_msl_m + alt_rel, loop.time_s)
        return M.MAV_RESULT_ACCEPTED
