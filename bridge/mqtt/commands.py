"""The commands a broker client may send on ``<prefix>/<vehicle>/command`` (JSON objects).

- ``{"command": "mode", "mode": NAME}``: change mode; NAME an ArduPlane mode (AUTO, RTL,
  LOITER, GUIDED, TAKEOFF, FBWA, STABILIZE, MANUAL; any case).
- ``{"command": "rtl"}``: mode RTL.
- ``{"command": "fail", "fault": NAME[, "value": V]}``: inject a sitl.sim.faults failure now
  (gps-loss, gps-restore, engine, engine-restore, SENSOR-stuck|bias|noise|restore; V a
  number, or a list, for the faults that take one).
- ``{"command": "wind", "speed_mps": S, "from_deg": D}``: set the steady wind now (S >= 0
  [m/s], D [deg true] where it blows from).

Every command may carry ``id`` (a string or number), echoed in its answer. Each is
answered on ``<prefix>/<vehicle>/command/ack``: ``{"ok": true, "command": ..., "id": ...,
"t_s": ...}`` once applied (at the next simulator step), or ``{"ok": false, "error":
"..."}`` at once when it cannot be understood. Who may send them is the broker's
business: guard the command topic with its ACL (docker/mosquitto.conf).
"""

import json
import math
from dataclasses import dataclass
from typing import Any

from sitl.autopilot.autopilot import Mode
from sitl.sim.faults import KNOWN, ScheduledFault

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
    if len(raw) > MAX_COMMAND_BYTES:
        raise CommandError(f"command too long ({len(raw)} bytes > {MAX_COMMAND_BYTES})")
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise CommandError(f"command is not JSON: {error}") from None
    if not isinstance(data, dict):
        raise CommandError('command must be a JSON object like {"command": "rtl"}')
    request_id = data.get("id")
    if not (request_id is None or isinstance(request_id, str | int | float)):
        raise CommandError("id must be a string or a number")
    name = data.get("command")
    if name not in NAMES:
        raise CommandError(
            f"unknown command {name!r} (known: {', '.join(NAMES)})", request_id=request_id
        )
    try:
        if name == "rtl":
            return ModeCommand(Mode.RTL, request_id)
        if name == "mode":
            return ModeCommand(_mode(data.get("mode")), request_id)
        if name == "fail":
            return FaultCommand(_fault(data.get("fault"), data.get("value")), request_id)
        speed = _number(data, "speed_mps")
        if speed < 0.0:
            raise ValueError(f"speed_mps must be >= 0, got {speed:g}")
        return WindCommand(speed, _number(data, "from_deg") % 360.0, request_id)
    except ValueError as error:
        raise CommandError(f"{name}: {error}", request_id=request_id) from None


def _mode(value: Any) -> Mode:
    """The Mode called ``value`` (case-insensitive)."""
    if not isinstance(value, str) or value.upper() not in Mode.__members__:
        raise ValueError(f"unknown mode {value!r} (known: {', '.join(Mode.__members__)})")
    return Mode[value.upper()]


def _number(data: dict[str, Any], key: str) -> float:
    """``data[key]`` as a finite float."""
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{key} must be a finite number, got {value!r}")
    return float(value)


def _fault(name: Any, value: Any) -> ScheduledFault:
    """The fault ``name`` with ``value`` (None, a number or a list), checked as sitl.sim.faults."""
    if not isinstance(name, str) or name not in KNOWN:
        raise ValueError(f"unknown fault {name!r} (known: {', '.join(sorted(KNOWN))})")
    values = [] if value is None else value if isinstance(value, list) else [value]
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        raise ValueError(f"fault value must be a number or a list of numbers, got {value!r}")
    text = name + ("=" + "/".join(repr(float(v)) for v in values) if values else "") + "@0"
    fault = ScheduledFault.parse(text)
    return fault


def ack(command: str | None, request_id: Any, t_s: float | None, error: str | None) -> str:
    """The JSON answer to a command: ok with the simulated time, or the error."""
    answer: dict[str, Any] = {"ok": error is None, "command": command, "id": request_id}
    if t_s is not None:
        answer["t_s"] = t_s
    if error is not None:
        answer["error"] = error
    return json.dumps(answer, separators=(",", ":"))
