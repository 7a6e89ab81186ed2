"""The simulator's part of a recorded tlog: ids, channel layout, texts and the config codec.

Shared by the writer (bridge/recording/recorder.py, which documents the format) and the
reader (bridge/recording/reader.py). Everything here is pure: no files, no sockets.
"""

import json
import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from sitl import json_input
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.model.state import State
from sitl.profile.aircraft import AircraftProfile, ModelOptions, load_aircraft
from sitl.sim.faults import ScheduledFault
from sitl.sim.simulation import SimulationConfig
from sitl.sim.world import WorldConfig

FORMAT_NAME = "sitl-bridge-tlog"
FORMAT_VERSION = 1

# The simulator's own frames: system 1, component 51 = MAV_COMP_ID_USER27, as the
# simulator side of bridge/px4/link.py (a component no autopilot or GCS uses).
SIM_SYSTEM_ID = 1
SIM_COMPONENT_ID = 51
# The vehicle (built-in autopilot) a ground station talks to: system 1, component 1.
VEHICLE_SYSTEM_ID = 1

# HIL_ACTUATOR_CONTROLS.controls[] of the simulator's frames: the sitl.model.state.Controls
# applied over one physics step, in the simulator's normalised units (surfaces [-1, 1]
# with the book's signs, throttle and brake [0, 1]); channels 5..15 are 0. This is NOT
# PX4's output-channel map: PX4's own HIL_ACTUATOR_CONTROLS come from PX4's component.
CONTROL_CHANNELS = ("aileron", "elevator", "rudder", "throttle", "brake")
ACTUATOR_CHANNELS = 16

# STATUSTEXT (MAVLink 2: text[50], id, chunk_seq) carries the simulator's texts. A
# text longer than one chunk is split into 50-byte chunks of one id (1..65535), the
# last shorter than 50 bytes (MAVLink's end of a chunked text); id 0 is a single chunk.
STATUSTEXT_CHUNK_BYTES = 50
MAX_STATUSTEXT_ID = 65535
CONFIG_PREFIX = "SITL_CONFIG "  # + JSON: what re-runs the physics (config_to_json)
MISSION_PREFIX = "SITL_MISSION "  # + JSON: the autopilot's mission items
EVENT_PREFIX = "SITL_EVENT "  # + JSON: {"t_s", "kind", "message", ...}
PREFIXES = (CONFIG_PREFIX, MISSION_PREFIX, EVENT_PREFIX)

# MAV_SEVERITY of the texts
SEVERITY_CRITICAL = 2
SEVERITY_WARNING = 4
SEVERITY_NOTICE = 5
SEVERITY_INFO = 6

US_PER_S = 1_000_000
# sitl replay --check: the largest position deviation from the recorded truth that
# passes [m] (an exact replay deviates by 0; a changed physics by metres)
DEFAULT_TOLERANCE_M = 1.0


def time_us(time_s: float) -> int:
    """Simulated time [s] -> whole microseconds (the record's and messages' unit)."""
    return round(time_s * US_PER_S)


def float32(x: float) -> float:
    """``x`` rounded to the nearest float32 (what a MAVLink float field carries)."""
    return float(np.float32(x))


def text_chunks(text: str) -> list[bytes]:
    """A text as STATUSTEXT chunks (ASCII): 50 bytes each, the last shorter than 50."""
    data = text.encode("ascii")
    if len(data) % STATUSTEXT_CHUNK_BYTES == 0:
        data += b" "  # so the last chunk is short: JSON allows trailing blanks
    return [
        data[i : i + STATUSTEXT_CHUNK_BYTES] for i in range(0, len(data), STATUSTEXT_CHUNK_BYTES)
    ]


class TextAssembler:
    """Joins chunked STATUSTEXTs back into texts, per (system, component, id)."""

    def __init__(self) -> None:
        """No partial texts yet."""
        self._parts: dict[tuple[int, int, int], list[bytes]] = {}

    def add(self, system: int, component: int, text: bytes, ident: int) -> str | None:
        """One chunk (text without NUL padding); the whole text once its last chunk came."""
        if ident == 0:
            return text.decode("ascii", "replace")
        key = (system, component, ident)
        parts = self._parts.setdefault(key, [])
        parts.append(text)
        if len(text) < STATUSTEXT_CHUNK_BYTES:
            del self._parts[key]
            return b"".join(parts).decode("ascii", "replace")
        return None


def aircraft_fingerprint(aircraft: AircraftProfile, options: ModelOptions) -> str:
    """SHA-256 (hex) of the numbers the physics uses (the packed aircraft vector)."""
    import hashlib

    return hashlib.sha256(aircraft.pack(options).astype("<f8").tobytes()).hexdigest()


def _finite_or_text(x: float) -> float | str:
    return x if math.isfinite(x) else repr(x)


def config_to_json(config: WorldConfig, extra: Mapping[str, Any] | None = None) -> str:
    """The config needed to re-run the physics, as compact JSON (floats exact: repr).

    Sensors only as present or not (they do not act on the physics; the seed that
    makes them is ``seed``). The aircraft by name, with the fingerprint of its numbers.
    """
    sim = config.simulation
    data: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "aircraft": config.aircraft.name,
        "aircraft_sha256": aircraft_fingerprint(config.aircraft, sim.options),
        "environment": {
            "atmosphere": config.environment.atmosphere,
            "earth": config.environment.earth,
            "ground_alt_m": config.environment.ground_alt_m,
            "engine_failed": config.environment.engine_failed,
        },
        "start": asdict(config.start),
        "simulation": {
            "dt_s": sim.dt_s,
            "integrator": sim.integrator,
            "options": asdict(sim.options),
        },
        "steady_wind": asdict(config.steady_wind),
        "turbulence": config.turbulence,
        "faults": [
            {"name": f.name, "time_s": _finite_or_text(f.time_s), "value": list(f.value)}
            for f in config.faults
        ],
        "sensors": config.sensors is not None,
        "seed": int(config.seed),
    }
    data.update(extra or {})
    return json.dumps(data, separators=(",", ":"), allow_nan=False)


class RecordedConfigError(ValueError):
    """A recorded config that cannot be rebuilt: names the field and why."""


def world_config_from_json(
    data: Mapping[str, Any], aircraft: AircraftProfile | None = None
) -> WorldConfig:
    """The WorldConfig of a recorded config (sensors off: they do not act on the physics).

    ``aircraft`` None: the profile loaded by its recorded name.
    """
    try:
        if data.get("format") != FORMAT_NAME:
            raise RecordedConfigError(f"not a {FORMAT_NAME} config (format {data.get('format')!r})")
        if data.get("version") != FORMAT_VERSION:
            raise RecordedConfigError(
                f"config version {data.get('version')!r}; this reader knows {FORMAT_VERSION}"
            )
        env = data["environment"]
        sim = data["simulation"]
        start = dict(data["start"])
        start["quaternion"] = tuple(start["quaternion"])
        return WorldConfig(
            aircraft=aircraft if aircraft is not None else load_aircraft(data["aircraft"]),
            environment=Environment(
                atmosphere=env["atmosphere"],
                earth=env["earth"],
                ground_alt_m=env["ground_alt_m"],
                engine_failed=bool(env["engine_failed"]),
            ),
            start=State(**start),
            simulation=SimulationConfig(
                dt_s=float(sim["dt_s"]),
                integrator=sim["integrator"],
                options=ModelOptions(**sim["options"]),
            ),
            steady_wind=SteadyWind(**data["steady_wind"]),
            turbulence=data["turbulence"],
            faults=tuple(
                ScheduledFault(f["name"], float(f["time_s"]), tuple(f["value"]))
                for f in data["faults"]
            ),
            sensors=None,
            seed=int(data["seed"]),
        )
    except KeyError as missing:
        raise RecordedConfigError(f"recorded config lacks {missing}") from None
    except (TypeError, ValueError) as error:
        if isinstance(error, RecordedConfigError):
            raise
        raise RecordedConfigError(f"recorded config: {error}") from None


def parse_prefixed(text: str) -> tuple[str, Any] | None:
    """(prefix, decoded JSON) of one of the simulator's texts; None for any other text."""
    for prefix in PREFIXES:
        if text.startswith(prefix):
            try:
                return prefix, json_input.loads(text[len(prefix) :])
            except ValueError as error:  # (json_input: nesting too deep, digits, not JSON)
                raise RecordedConfigError(f"{prefix.strip()} text is not JSON: {error}") from None
    return None
