"""The commands a broker client may send on ``<prefix>/<vehicle>/command`` (JSON objects).

- ``{"command": "mode", "mode": NAME}``: change mode; NAME an ArduPlane mode (AUTO, RTL,
  LOITER, GUIDED, TAKEOFF, FBWA, STABILIZE, MANUAL; any case).
- ``{"command": "rtl"}``: mode RTL.
- ``{"command": "fail", "fault": NAME[, "value": V]}``: inject a sitl.sim.faults failure now
  (gps-loss, gps-restore, engine, engine-restore, SENSOR-stuck|bias|noise|restore; V a
  number, or a list, for the faults that take one).
- ``{"command": "wind", "speed_mps": S, "from_deg": D}``: set the steady wind now (S
  [m/s], D [deg true] where it blows from; the ranges of every wind path,
  sitl.environment.wind.check_wind: 0..60 m/s, -360..360 deg).

Every command may carry ``id`` (a string or number), echoed in its answer. Each is
answered on ``<prefix>/<vehicle>/command/ack``: ``{"ok": true, "command": ..., "id": ...,
"t_s": ...}`` once applied (at the next simulator step), or ``{"ok": false, "error":
"..."}`` at once when it cannot be understood: every payload is answered, whatever it
holds. A payload longer than ``MAX_COMMAND_BYTES`` (4096 bytes; a command is a few
dozen) is refused unread; JSON nested too deeply or with an integer beyond float range
is refused with the reason (sitl.json_input). Who may send them is the broker's
business: guard the command topic with its ACL (docker/mosquitto.conf).
"""

import json
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from sitl import json_input
from sitl.autopilot.modes import Mode
from sitl.environment.wind import FULL_CIRCLE_DEG, check_wind
from sitl.sim.faults import KNOWN, ScheduledFault

if TYPE_CHECKING:
    from sitl.autopilot.flight.loop import FlightLoop

NAMES = ("mode", "rtl", "fail", "wind")
# A command larger than this [bytes] is refused unread (a command is a few dozen bytes).
MAX_COMMAND_BYTES = 4096


class CommandError(ValueError):
    """A command that cannot be understood; ``request_id`` is its ``id`` if it had one."""

    def __init__(self, message: str, request_id: Any = None) -> None:
        """The error's text and the command's ``id``."""
        super().__init__(message)
        self.request_id = request_id


@dataclass(frozen=True)
class ModeCommand:
    """Change to ``mode``."""

    mode: Mode
    request_id: Any = None
    name: str = "mode"


@dataclass(frozen=True)
class FaultCommand:
    """Inject ``fault`` now (its time is ignored)."""

    fault: ScheduledFault
    request_id: Any = None
    name: str = "fail"


@dataclass(frozen=True)
class WindCommand:
    """Set the steady wind: speed [m/s], direction it blows from [deg true]."""

    speed_mps: float
    from_deg: float
    request_id: Any = None
    name: str = "wind"


Command = ModeCommand | FaultCommand | WindCommand


def parse_command(raw: bytes | str) -> Command:
    """The command in ``raw`` (module docstring); CommandError says what is wrong."""
    size = len(raw.encode("utf-8", "surrogatepass") if isinstance(raw, str) else raw)
    if size > MAX_COMMAND_BYTES:
        raise CommandError(f"command too long ({size} bytes > {MAX_COMMAND_BYTES})")
    try:
        data = json_input.loads(raw, parse_constant=_not_json)
    except ValueError as error:  # (JSONDecodeError, JsonInputError)
        raise CommandError(f"command is not JSON: {error}") from None
    if not isinstance(data, dict):
        raise CommandError('command must be a JSON object like {"command": "rtl"}')
    request_id = data.get("id")
    if not (
        request_id is None
        or (isinstance(request_id, str | int | float) and not isinstance(request_id, bool))
    ):
        raise CommandError("id must be a string or a number")
    name = data.get("command")
    if name not in NAMES:
        raise CommandError(
            f"unknown command {json_input.shown(name)} (known: {', '.join(NAMES)})",
            request_id=request_id,
        )
    try:
        if name == "rtl":
            return ModeCommand(Mode.RTL, request_id)
        if name == "mode":
            return ModeCommand(_mode(data.get("mode")), request_id)
        if name == "fail":
            return FaultCommand(_fault(data.get("fault"), data.get("value")), request_id)
        speed, from_deg = _number(data, "speed_mps"), _number(data, "from_deg")
        check_wind(speed, from_deg)
        return WindCommand(speed, from_deg % FULL_CIRCLE_DEG, request_id)
    except ValueError as error:
        raise CommandError(f"{name}: {error}", request_id=request_id) from None


def _not_json(name: str) -> float:
    """NaN and Infinity are not JSON (they could not be echoed in an answer)."""
    raise ValueError(f"{name} is not a JSON number")


def _mode(value: Any) -> Mode:
    """The Mode called ``value`` (case-insensitive)."""
    if not isinstance(value, str) or value.upper() not in Mode.__members__:
        raise ValueError(
            f"unknown mode {json_input.shown(value)} (known: {', '.join(Mode.__members__)})"
        )
    return Mode[value.upper()]


def _number(data: dict[str, Any], key: str) -> float:
    """``data[key]`` as a finite float."""
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{key} must be a finite number, got {json_input.shown(value)}")
    return float(value)


def _fault(name: Any, value: Any) -> ScheduledFault:
    """The fault ``name`` with ``value`` (None, a number or a list), checked as sitl.sim.faults."""
    if not isinstance(name, str) or name not in KNOWN:
        raise ValueError(
            f"unknown fault {json_input.shown(name)} (known: {', '.join(sorted(KNOWN))})"
        )
    values = [] if value is None else value if isinstance(value, list) else [value]
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        raise ValueError(
            f"fault value must be a number or a list of numbers, got {json_input.shown(value)}"
        )
    text = name + ("=" + "/".join(repr(float(v)) for v in values) if values else "") + "@0"
    fault = ScheduledFault.parse(text)
    return fault


def apply_command(loop: "FlightLoop", command: Command, t_s: float, reason: str) -> str | None:
    """Carry out ``command`` on ``loop`` now (the simulator's thread); None, or why it failed.

    A mode change names ``reason`` in the autopilot's event; a fault the vehicle cannot
    take (a sensor not fitted) or a wind out of range is the error returned, not raised.
    """
    try:
        if isinstance(command, ModeCommand):
            loop.autopilot.set_mode(command.mode, t_s, reason=reason)
        elif isinstance(command, FaultCommand):
            loop.world.inject(command.fault)
        elif isinstance(command, WindCommand):
            loop.world.set_wind(command.speed_mps, command.from_deg)
    except (KeyError, ValueError) as exc:  # e.g. a fault of a sensor not fitted
        return f"{command.name}: cannot apply: {exc}"
    return None


def ack(command: str | None, request_id: Any, t_s: float | None, error: str | None) -> str:
    """The JSON answer to a command: ok with the simulated time, or the error."""
    answer: dict[str, Any] = {"ok": error is None, "command": command, "id": request_id}
    if t_s is not None:
        answer["t_s"] = t_s
    if error is not None:
        answer["error"] = error
    return json.dumps(answer, separators=(",", ":"))
