"""The MAVLink mission protocol of the vehicle: upload, download, clear, set current.

One ``MissionProtocol`` serves every client. Uploads are kept per (peer,
mission_type): MISSION_COUNT -> the vehicle asks for each item in turn (MISSION_
REQUEST_INT, or MISSION_REQUEST to a client that answers with plain MISSION_ITEM)
-> one MISSION_ACK after the last item. Each item is checked as it arrives; the
first bad one ends the upload with the matching MAV_MISSION_* result and the
mission flown before stays (nothing changes until the last item is in). A request
unanswered for ``RETRY_S`` of wall time is sent again, ``RETRIES`` times, then the
upload is dropped (the clients' own timeouts are 0.5 s with 5 retries).

Seq 0 and home (ArduPilot identity). ArduPilot keeps home at seq 0: MAVProxy,
QGroundControl's APM plugin and waypoint files send home there, in an absolute
frame (MAV_FRAME_GLOBAL or GLOBAL_INT). MAVSDK's Mission plugin sends its first real
waypoint at seq 0 in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT. So with ``home_at_seq0`` an
upload whose item 0 is a NAV_WAYPOINT in an absolute frame is read as home-plus-
mission (item 0 is not flown), and any other as a mission from seq 0. The wire
numbering follows the last upload: ``offset`` (1 with home at seq 0, else 0) turns
the autopilot's item index into the seq that MISSION_CURRENT, MISSION_ITEM_REACHED,
downloads and DO_JUMP use. A download gives back what was uploaded, with seq 0 the
vehicle's current home when the home slot is in use. Without ``home_at_seq0`` (PX4
and generic identities) seq 0 is always an item, as PX4 does.

Only MAV_MISSION_TYPE_MISSION is stored. FENCE and RALLY lists are empty: a download
says 0 items, an upload is refused with MAV_MISSION_UNSUPPORTED. Any other
mission_type gets MAV_MISSION_INVALID. Degrees E7 and MAVLink frames appear only
here and in bridge/vehicle/vehicle.py; the autopilot gets ``MissionItem``s in SI.

The items on the wire, their range checks and their conversion to the autopilot's
items are ``bridge.vehicle.mission_items``.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Peer
from bridge.vehicle.mission_items import (
    ABSOLUTE_FRAMES,
    ALTITUDE_CURRENT,
    EMPTY_TYPES,
    GUIDED_CURRENT,
    TYPE_ALL,
    TYPE_MISSION,
    MissionRefusedError,
    WireItem,
    check_item,
    check_position,
    from_mission_item,
    home_item,
    to_mission_item,
)
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.params import AutopilotParams
from sitl.geodesy import LocalFrame

# The most items one mission may have (NO_SPACE beyond): ArduPilot's storage without
# an SD card holds 724 items on a Pixhawk 1; we take a round number below it.
MAX_MISSION_ITEMS = 700
RETRY_S = 0.5  # wall seconds before an unanswered MISSION_REQUEST is sent again
RETRIES = 5


@dataclass
class Upload:
    """One client's upload in progress."""

    mission_type: int
    count: int
    items: list[WireItem] = field(default_factory=list)
    use_int: bool = True  # ask with MISSION_REQUEST_INT until the client sends MISSION_ITEM
    requested_s: float = 0.0  # wall clock of the last request
    retries: int = 0


@dataclass(frozen=True)
class MissionHost:
    """What the protocol needs from the vehicle (callbacks; SI in, SI out).

    ``reply(peer, message)`` sends to one peer; ``apply(items)`` gives the autopilot a
    new mission (a reason string if it refuses); ``home()`` is the vehicle's home;
    ``current()`` the autopilot's current item index (None: none); ``set_current(i)``
    jumps to item i (ValueError if it cannot); ``guided(lat, lon, alt_rel)`` flies to a
    point in GUIDED; ``text(message)`` tells the ground stations (STATUSTEXT);
    ``params()`` the autopilot's parameters (None: none yet), for the checks a command
    makes too (DO_CHANGE_SPEED's airspeed range).
    """

    reply: Callable[[Peer, Any], None]
    apply: Callable[[list[MissionItem]], str | None]
    home: Callable[[], LocalFrame | None]
    current: Callable[[], int | None]
    set_current: Callable[[int], None]
    guided: Callable[[float, float, float], None]
    text: Callable[[str], None]
    params: Callable[[], AutopilotParams | None] | None = None


class MissionProtocol:
    """The vehicle's side of the mission protocol for every client (module docstring)."""

    def __init__(
        self,
        host: MissionHost,
        home_at_seq0: bool,
        own_ids: tuple[int, int],
        max_items: int = MAX_MISSION_ITEMS,
    ) -> None:
        """``own_ids``: the vehicle's (system, component), to ignore what is not for it."""
        self.host = host
        self.home_at_seq0 = home_at_seq0
        self.own_ids = own_ids
        self.max_items = max_items
        self.offset = 1 if home_at_seq0 else 0
        self.wire: list[WireItem] = []  # as uploaded (seq 0 home when offset 1)
        self.uploads: dict[tuple[Peer, int], Upload] = {}
        self.refused = 0
        self.accepted = 0

    # --- the mission the autopilot flies
    def adopt(self, items: list[MissionItem], home: LocalFrame | None) -> None:
        """Take the autopilot's mission as the wire mission (a mission set by the runner)."""
        self.offset = 1 if self.home_at_seq0 else 0
        wire = [
            from_mission_item(i + self.offset, item, self.offset) for i, item in enumerate(items)
        ]
        if self.offset:
            home = home if home is not None else LocalFrame(0.0, 0.0, 0.0)
            wire.insert(0, home_item(home))
        self.wire = wire if items else []

    @property
    def total(self) -> int:
        """Items in the mission, home excluded (MISSION_CURRENT.total)."""
        return max(0, len(self.wire) - self.offset) if self.wire else 0

    def wire_seq(self, index: int) -> int:
        """The seq on the wire of the autopilot's item ``index``."""
        return index + self.offset

    def _items_for_download(self) -> list[WireItem]:
        if not self.wire:
            return []
        items = list(self.wire)
        home = self.host.home()
        if self.offset and home is not None:
            items[0] = home_item(home)
        current = self.host.current()
        if current is not None:
            seq = self.wire_seq(current)
            items = [replace(w, current=int(w.seq == seq)) for w in items]
        return items

    # --- the messages
    def handle(self, peer: Peer, message: Any) -> bool:
        """Handle a mission message from ``peer``; False if it is not one (or not for us)."""
        kind = message.get_type()
        handler = self._HANDLERS.get(kind)
        if handler is None:
            return False
        if not self._for_us(message):
            return True
        handler(self, peer, message)
        return True

    def _for_us(self, message: Any) -> bool:
        system, component = self.own_ids
        return message.target_system in (0, system) and message.target_component in (
            0,
            component,
        )

    def _target(self, peer: Peer) -> tuple[int, int]:
        return (peer.system_id or 0, peer.component_id or 0)

    def _ack(self, peer: Peer, result: int, mission_type: int) -> None:
        target = self._target(peer)
        self.host.reply(
            peer, mavlink.MAVLink_mission_ack_message(target[0], target[1], result, mission_type)
        )

    def _refuse(self, peer: Peer, refused: MissionRefusedError, mission_type: int) -> None:
        self.refused += 1
        self.host.text(f"Mission refused: {refused}")
        self._ack(peer, refused.result, mission_type)

    def _on_count(self, peer: Peer, message: Any) -> None:
        mission_type = getattr(message, "mission_type", TYPE_MISSION)
        self.uploads.pop((peer, mission_type), None)
        if mission_type in EMPTY_TYPES:
            refused = MissionRefusedError(
                mavlink.MAV_MISSION_UNSUPPORTED, f"mission_type {mission_type} not supported"
            )
            self._refuse(peer, refused, mission_type)
            return
        if mission_type != TYPE_MISSION:
            refused = MissionRefusedError(
                mavlink.MAV_MISSION_INVALID, f"mission_type {mission_type}"
            )
            self._refuse(peer, refused, mission_type)
            return
        if message.count > self.max_items:
            refused = MissionRefusedError(
                mavlink.MAV_MISSION_NO_SPACE,
                f"{message.count} items, more than the limit of {self.max_items}",
            )
            self._refuse(peer, refused, mission_type)
            return
        if message.count == 0:
            self._install([], peer, mission_type)
            return
        upload = Upload(mission_type, message.count)
        self.uploads[(peer, mission_type)] = upload
        self._request(peer, upload)

    def _request(self, peer: Peer, upload: Upload) -> None:
        seq = len(upload.items)
        target = self._target(peer)
        if upload.use_int:
            request = mavlink.MAVLink_mission_request_int_message(
                target[0], target[1], seq, upload.mission_type
            )
        else:
            request = mavlink.MAVLink_mission_request_message(
                target[0], target[1], seq, upload.mission_type
            )
        upload.requested_s = time.monotonic()
        self.host.reply(peer, request)

    def _on_item(self, peer: Peer, message: Any) -> None:
        mission_type = getattr(message, "mission_type", TYPE_MISSION)
        upload = self.uploads.get((peer, mission_type))
        if upload is None:
            if message.current in (GUIDED_CURRENT, ALTITUDE_CURRENT):
                self._guided(peer, WireItem.of(message))
            return  # (a late duplicate of a finished upload: nothing to do)
        upload.use_int = message.get_type() == "MISSION_ITEM_INT"
        if message.seq != len(upload.items):
            if message.seq < len(upload.items):
                return  # a duplicate: the next request is on its way
            self._request(peer, upload)  # ahead of what was asked: ask again
            return
        item = WireItem.of(message)
        try:
            check_item(item, upload.count, self.host.params() if self.host.params else None)
        except MissionRefusedError as refused:
            del self.uploads[(peer, mission_type)]
            self._refuse(peer, refused, mission_type)
            return
        upload.items.append(item)
        upload.retries = 0
        if len(upload.items) < upload.count:
            self._request(peer, upload)
            return
        del self.uploads[(peer, mission_type)]
        self._install(upload.items, peer, mission_type)

    def _install(self, items: list[WireItem], peer: Peer, mission_type: int) -> None:
        """A complete upload: convert, hand to the autopilot, ACK."""
        offset = (
            1
            if self.home_at_seq0
            and items
            and items[0].frame in ABSOLUTE_FRAMES
            and items[0].command == Command.NAV_WAYPOINT
            else 0
        )
        home = self.host.home() or LocalFrame(0.0, 0.0, 0.0)
        try:
            flown = [to_mission_item(w, home, offset) for w in items[offset:]]
        except ValueError as exc:  # (MissionItem or its conversion refusing a value)
            self._refuse(
                peer, MissionRefusedError(mavlink.MAV_MISSION_ERROR, str(exc)), mission_type
            )
            return
        reason = self.host.apply(flown)
        if reason is not None:
            self._refuse(
                peer, MissionRefusedError(mavlink.MAV_MISSION_DENIED, reason), mission_type
            )
            return
        self.offset = offset if items else (1 if self.home_at_seq0 else 0)
        self.wire = list(items)
        self.accepted += 1
        self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _guided(self, peer: Peer, item: WireItem) -> None:
        """A MISSION_ITEM with current 2 (go there in GUIDED) or 3 (new altitude)."""
        home = self.host.home()
        if home is None:
            self._ack(peer, mavlink.MAV_MISSION_ERROR, TYPE_MISSION)
            return
        try:
            check_position(item, "guided target", latlon=item.current == GUIDED_CURRENT)
        except MissionRefusedError as refused:
            self._refuse(peer, refused, TYPE_MISSION)
            return
        alt = item.z - home.alt_msl_m if item.frame in ABSOLUTE_FRAMES else item.z
        if item.current == ALTITUDE_CURRENT:
            self.host.guided(math.nan, math.nan, alt)
        else:
            self.host.guided(item.x, item.y, alt)
        self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, TYPE_MISSION)

    def _on_request_list(self, peer: Peer, message: Any) -> None:
        mission_type = getattr(message, "mission_type", TYPE_MISSION)
        if mission_type in EMPTY_TYPES:
            count = 0
        elif mission_type == TYPE_MISSION:
            count = len(self.wire)
        else:
            self._ack(peer, mavlink.MAV_MISSION_INVALID, mission_type)
            return
        target = self._target(peer)
        self.host.reply(
            peer, mavlink.MAVLink_mission_count_message(target[0], target[1], count, mission_type)
        )

    def _on_request(self, peer: Peer, message: Any) -> None:
        mission_type = getattr(message, "mission_type", TYPE_MISSION)
        items = self._items_for_download() if mission_type == TYPE_MISSION else []
        if not 0 <= message.seq < len(items):
            self._ack(peer, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)
            return
        as_int = message.get_type() == "MISSION_REQUEST_INT"
        self.host.reply(peer, items[message.seq].message(self._target(peer), as_int))

    def _on_clear(self, peer: Peer, message: Any) -> None:
        mission_type = getattr(message, "mission_type", TYPE_MISSION)
        if mission_type in (TYPE_MISSION, TYPE_ALL):
            reason = self.host.apply([])
            if reason is not None:
                self._refuse(
                    peer, MissionRefusedError(mavlink.MAV_MISSION_DENIED, reason), mission_type
                )
                return
            self.wire = []
            self.offset = 1 if self.home_at_seq0 else 0
        elif mission_type not in EMPTY_TYPES:
            self._ack(peer, mavlink.MAV_MISSION_INVALID, mission_type)
            return
        self._ack(peer, mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _on_set_current(self, peer: Peer, message: Any) -> None:
        self.set_current_wire(message.seq)

    def set_current_wire(self, seq: int) -> str | None:
        """Jump to the item at wire ``seq`` (MISSION_SET_CURRENT, command 224); error text."""
        index = seq - self.offset
        if self.offset and seq == 0:
            index = 0  # ArduPilot: seq 0 (home) restarts the mission at its first item
        try:
            self.host.set_current(index)
        except ValueError as exc:
            self.host.text(f"Set current {seq} refused: {exc}")
            return str(exc)
        return None

    def _on_ack(self, peer: Peer, message: Any) -> None:
        """A client's ACK of a download (or of our refusal): nothing to keep."""

    _HANDLERS: ClassVar[dict[str, Callable[["MissionProtocol", Peer, Any], None]]] = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM": _on_item,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST": _on_request,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_CLEAR_ALL": _on_clear,
        "MISSION_SET_CURRENT": _on_set_current,
        "MISSION_ACK": _on_ack,
    }

    # --- time
    def poll(self) -> None:
        """Ask again for items not answered within RETRY_S; drop uploads out of retries."""
        if not self.uploads:
            return
        now = time.monotonic()
        for key, upload in list(self.uploads.items()):
            if now - upload.requested_s < RETRY_S:
                continue
            peer = key[0]
            if upload.retries >= RETRIES or peer not in peer.endpoint.peers:
                del self.uploads[key]
                self.host.text(f"Mission upload from {peer} timed out")
                continue
            upload.retries += 1
            self._request(peer, upload)
