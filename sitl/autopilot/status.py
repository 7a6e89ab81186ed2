"""What the autopilot reports: its events and the status of its last update.

``AutopilotEvent``s (mode changes, mission events, home, arming, failsafes, take-off
and landing phases) go to a list that only grows; the services of ``bridge/`` read
it with an event cursor. ``AutopilotStatus`` is the last update's demands (SI, the
frames of ``Estimate``).
"""

from dataclasses import dataclass, field
from typing import NamedTuple

from sitl.autopilot.control.guidance import GuidanceOutput
from sitl.autopilot.control.tecs import TecsOutput
from sitl.autopilot.mission.executor import NavTarget
from sitl.autopilot.modes import Mode
from sitl.model.state import Controls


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
