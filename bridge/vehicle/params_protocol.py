"""The MAVLink parameter protocol of the vehicle over a ``ParamTable``.

PARAM_REQUEST_LIST -> every parameter as PARAM_VALUE (index and count), streamed a
few per tick so that a list never floods a link (``LIST_PER_POLL``);
PARAM_REQUEST_READ by name (param_index -1) or by index -> one PARAM_VALUE;
PARAM_SET -> the parameter set and its PARAM_VALUE sent to every client (as
ArduPilot and PX4 do). A PARAM_SET out of range, not finite or refused by the
autopilot's own checks keeps the value and is answered with the current value
(and a STATUSTEXT naming the reason). Every value is MAV_PARAM_TYPE_REAL32; integer
parameters are sent as their value in a float (PARAM_ENCODE_C_CAST).
"""

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bridge.mavlink.dialect import mavlink
from bridge.mavlink.endpoints import Peer
from sitl.autopilot.param_table import ParamTable, SetResult

LIST_PER_POLL = 20  # PARAM_VALUEs of a list sent per poll (per tick of the vehicle)
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def _name(raw: Any) -> str:
    """param_id (16 chars, NUL-padded, bytes or str) -> name."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0].strip()


@dataclass(frozen=True)
class ParamsHost:
    """What the protocol needs from the vehicle: send, tell, and apply a change."""

    reply: Callable[[Peer | None, Any], None]  # peer None: every client
    text: Callable[[str], None]
    applied: Callable[[SetResult], None]


class ParamsProtocol:
    """PARAM_* messages for one vehicle (module docstring)."""

    def __init__(self, table: ParamTable, host: ParamsHost, own_ids: tuple[int, int]) -> None:
        """Serve ``table``; ``own_ids``: the vehicle's (system, component)."""
        self.table = table
        self.host = host
        self.own_ids = own_ids
        self._lists: deque[tuple[Peer, int]] = deque()  # (peer, next index)
        self.refused = 0
        self.set_count = 0

    def value_message(self, index: int) -> Any:
        """PARAM_VALUE of parameter ``index``."""
        spec = self.table.specs[index]
        return mavlink.MAVLink_param_value_message(
            spec.name.encode("ascii"),
            self.table.value(spec.name),
            REAL32,
            len(self.table),
            index,
        )

    def handle(self, peer: Peer, message: Any) -> bool:
        """Handle a PARAM_* message; False if it is not one."""
        kind = message.get_type()
        if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return False
        system, component = self.own_ids
        if message.target_system not in (0, system) or message.target_component not in (
            0,
            component,
        ):
            return True
        if kind == "PARAM_REQUEST_LIST":
            self._lists = deque(entry for entry in self._lists if entry[0] is not peer)
            self._lists.append((peer, 0))
        elif kind == "PARAM_REQUEST_READ":
            self._read(peer, message)
        else:
            self._set(peer, message)
        return True

    def _read(self, peer: Peer, message: Any) -> None:
        if message.param_index >= 0:
            index = message.param_index
            if index >= len(self.table):
                self.host.text(f"Param index {index} out of range 0..{len(self.table) - 1}")
                return
        else:
            name = _name(message.param_id)
            try:
                index = self.table.index(name)
            except KeyError:
                self.host.text(f"Param {name!r} unknown")
                return
        self.host.reply(peer, self.value_message(index))

    def _set(self, peer: Peer, message: Any) -> None:
        name = _name(message.param_id)
        try:
            index = self.table.index(name)
        except KeyError:
            self.refused += 1
            self.host.text(f"Param {name!r} unknown")
            return
        try:
            result = self.table.set(name, float(message.param_value))
        except ValueError as exc:
            self.refused += 1
            self.host.text(f"Param refused: {exc}")
            self.host.reply(peer, self.value_message(index))  # the value kept
            return
        self.set_count += 1
        self.host.applied(result)
        self.host.reply(None, self.value_message(index))

    def poll(self) -> None:
        """Send the next PARAM_VALUEs of the lists being streamed."""
        budget = LIST_PER_POLL
        while self._lists and budget > 0:
            peer, index = self._lists[0]
            if peer not in peer.endpoint.peers:
                self._lists.popleft()
                continue
            end = min(len(self.table), index + budget)
            for i in range(index, end):
                self.host.reply(peer, self.value_message(i))
            budget -= end - index
            if end >= len(self.table):
                self._lists.popleft()
            else:
                self._lists[0] = (peer, end)
