"""A recorded tlog read back: config, controls, truth, events, missions, vehicle frames.

The format is bridge/recording/recorder.py's. ``load_recording(path)`` reads any tlog; the
simulator's parts (component 51) are there only if sitl recorded it. A file that is
not a tlog raises TlogError naming the file and byte offset.
"""

import math
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bridge.mavlink.dialect import mavlink
from bridge.recording.format import (
    CONFIG_PREFIX,
    CONTROL_CHANNELS,
    EVENT_PREFIX,
    MISSION_PREFIX,
    SIM_COMPONENT_ID,
    SIM_SYSTEM_ID,
    US_PER_S,
    VEHICLE_SYSTEM_ID,
    RecordedConfigError,
    TextAssembler,
    parse_prefixed,
    world_config_from_json,
)
from bridge.recording.recorder import injected_fault
from bridge.recording.tlog import MAVLINK2_MAGIC, TlogError, mavlink_crc, read_records
from sitl import frames
from sitl.profile.aircraft import AircraftProfile
from sitl.sim.faults import ScheduledFault
from sitl.sim.world import WorldConfig

DEGE7 = 1e-7  # degE7 -> deg
MM = 1e-3  # mm -> m
CM = 1e-2  # cm -> m

# The fast path for the most numerous frame (one per physics step): its payload
# unpacked with struct, CRC checked as pymavlink does.
_HAC = mavlink.MAVLink_hil_actuator_controls_message
_HAC_PAYLOAD = struct.Struct("<QQ16fB")  # time_usec, flags, controls[16], mode (wire order)
_HAC_ID = mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
_MAVLINK2_HEADER = 10
MAV_TYPE_GCS = mavlink.MAV_TYPE_GCS  # a ground station's heartbeat: not the vehicle


@dataclass
class TruthSamples:
    """The recorded ground truth, one row per sample (SI, NED, body FRD)."""

    time_s: np.ndarray
    lat_deg: np.ndarray  # degE7 resolution
    lon_deg: np.ndarray
    alt_m: np.ndarray  # MSL, mm resolution
    quaternion: np.ndarray  # (n, 4) body -> NED, w x y z
    rates_radps: np.ndarray  # (n, 3)
    velocity_ned_mps: np.ndarray  # (n, 3), cm/s resolution
    true_airspeed_mps: np.ndarray
    north_m: np.ndarray  # LOCAL_POSITION_NED from the start (NaN where not recorded)
    east_m: np.ndarray
    down_m: np.ndarray

    def __len__(self) -> int:
        """Number of samples."""
        return len(self.time_s)


@dataclass
class Recording:
    """What a tlog holds (see bridge/recording/recorder.py for the simulator's parts)."""

    path: Path
    size_bytes: int
    records: int
    config: dict[str, Any] | None  # the SITL_CONFIG JSON (None: not a sitl recording)
    controls_time_s: np.ndarray  # start of each recorded physics step [s]
    controls: np.ndarray  # (n, 5): CONTROL_CHANNELS, as recorded (float32 values)
    truth: TruthSamples
    events: list[dict[str, Any]]
    missions: list[dict[str, Any]]
    # (us since epoch, frame) the vehicle sent: every frame of the system of the first
    # HEARTBEAT that is not a ground station's (the simulator's component aside)
    vehicle_frames: list[tuple[int, bytes]]
    message_counts: Counter[str] = field(default_factory=Counter)  # by type, every source
    texts: list[tuple[float, str]] = field(default_factory=list)  # other STATUSTEXTs
    bad_frames: int = 0
    mission_items: list[Any] = field(default_factory=list)  # MISSION_ITEM_INT frames seen
    first_us: int = 0
    last_us: int = 0

    @property
    def epoch_us(self) -> int:
        """The recording's epoch [us since the Unix epoch] (first record without a config)."""
        if self.config is not None and "epoch_us" in self.config:
            return int(self.config["epoch_us"])
        return self.first_us

    @property
    def duration_s(self) -> float:
        """Simulated time covered [s]: the last truth sample (or record) from the epoch."""
        if len(self.truth):
            return float(self.truth.time_s[-1])
        return (self.last_us - self.epoch_us) / US_PER_S

    def world_config(self, aircraft: AircraftProfile | None = None) -> WorldConfig:
        """The recorded world (sensors off); RecordedConfigError when there is none."""
        if self.config is None:
            raise RecordedConfigError(
                f"{self.path}: no {CONFIG_PREFIX.strip()} text: not recorded by sitl --record"
            )
        return world_config_from_json(self.config, aircraft)

    def injected_faults(self) -> list[ScheduledFault]:
        """The faults injected while flying (not in the config's schedule), in time order.

        RecordedConfigError for a fault event that names no fault the simulator has.
        """
        faults = []
        for event in self.events:
            try:
                fault = injected_fault(event)
            except (KeyError, TypeError, ValueError) as error:
                raise RecordedConfigError(
                    f"{self.path}: {EVENT_PREFIX.strip()} {event!r} is no fault: {error!r}"
                ) from None
            if fault is not None:
                faults.append(fault)
        return sorted(faults, key=lambda f: f.time_s)

    def waypoints(self) -> list[tuple[int, float, float, float]]:
        """(seq, lat, lon [deg], alt [m above home]) of the last mission's positioned items.

        The simulator's SITL_MISSION; else the MISSION_ITEM_INTs in the log (an upload).
        """
        if self.missions:
            items = self.missions[-1]["items"]
            return [
                (seq, i["lat_deg"], i["lon_deg"], i["alt_m"])
                for seq, i in enumerate(items)
                if i["lat_deg"] != 0.0 or i["lon_deg"] != 0.0
            ]
        return [
            (m.seq, m.x * DEGE7, m.y * DEGE7, m.z)
            for m in self.mission_items
            if m.x != 0 or m.y != 0
        ]


def _hac_fast(frame: bytes) -> tuple[int, tuple[float, ...]] | None:
    """(time_usec, controls) of the simulator's HIL_ACTUATOR_CONTROLS frame, else None."""
    if (
        frame[0] != MAVLINK2_MAGIC
        or frame[5] != SIM_SYSTEM_ID
        or frame[6] != SIM_COMPONENT_ID
        or int.from_bytes(frame[7:10], "little") != _HAC_ID
        or frame[2] & 1  # signed: the general path
    ):
        return None
    n = frame[1]
    crc = mavlink_crc(frame[1 : _MAVLINK2_HEADER + n], _HAC.crc_extra)
    if crc != int.from_bytes(frame[_MAVLINK2_HEADER + n : _MAVLINK2_HEADER + n + 2], "little"):
        return None
    payload = frame[_MAVLINK2_HEADER : _MAVLINK2_HEADER + n]
    payload += bytes(_HAC_PAYLOAD.size - n)  # MAVLink 2 strips trailing zeros
    values = _HAC_PAYLOAD.unpack(payload)
    return values[0], values[2 : 2 + len(CONTROL_CHANNELS)]


def load_recording(path: str | Path) -> Recording:
    """Read a tlog (TlogError: not one; RecordedConfigError: a broken SITL text)."""
    path = Path(path)
    if not path.is_file():
        raise TlogError(f"{path}: no such file")
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    assembler = TextAssembler()
    counts: Counter[str] = Counter()
    control_t: list[int] = []
    control_v: list[tuple[float, ...]] = []
    hsq: list[Any] = []
    lpn: dict[int, Any] = {}
    events: list[dict[str, Any]] = []
    missions: list[dict[str, Any]] = []
    texts: list[tuple[float, str]] = []
    by_system: dict[int, list[tuple[int, bytes]]] = {}  # frames not the simulator's
    vehicle_id: int | None = None  # the first non-GCS heartbeat's system
    mission_items: list[Any] = []
    config: dict[str, Any] | None = None
    bad = records = 0
    first_us = last_us = 0
    for stamp, frame in read_records(path):
        if records == 0:
            first_us = stamp
        records += 1
        last_us = stamp
        fast = _hac_fast(frame)
        if fast is not None:
            counts["HIL_ACTUATOR_CONTROLS"] += 1
            control_t.append(fast[0])
            control_v.append(fast[1])
            continue
        try:
            message = parser.decode(bytearray(frame))
        except mavlink.MAVError:
            bad += 1
            continue
        kind = message.get_type()
        counts[kind] += 1
        system, component = message.get_srcSystem(), message.get_srcComponent()
        from_sim = system == SIM_SYSTEM_ID and component == SIM_COMPONENT_ID
        if not from_sim:
            by_system.setdefault(system, []).append((stamp, frame))
            if kind == "HEARTBEAT" and vehicle_id is None and message.type != MAV_TYPE_GCS:
                vehicle_id = system
        if kind == "STATUSTEXT":
            text = assembler.add(
                system, component, message.text.encode("ascii", "replace"), message.id
            )
            if text is None:
                continue
            parsed = parse_prefixed(text) if from_sim else None
            if parsed is None:
                texts.append(((stamp - first_us) / US_PER_S, text))
                continue
            prefix, value = parsed[0], _checked(path, *parsed)
            if prefix == CONFIG_PREFIX and config is None:
                config = value
            elif prefix == MISSION_PREFIX:
                missions.append(value)
            elif prefix == EVENT_PREFIX:
                events.append(value)
        elif from_sim and kind == "HIL_STATE_QUATERNION":
            hsq.append(message)
        elif from_sim and kind == "LOCAL_POSITION_NED":
            lpn[message.time_boot_ms] = message
        elif kind == "MISSION_ITEM_INT":
            mission_items.append(message)
    return Recording(
        path=path,
        size_bytes=path.stat().st_size,
        records=records,
        config=config,
        controls_time_s=np.array(control_t, dtype=float) / US_PER_S,
        controls=np.array(control_v, dtype=float).reshape(-1, len(CONTROL_CHANNELS)),
        truth=_truth(hsq, lpn),
        events=events,
        missions=missions,
        vehicle_frames=by_system.get(VEHICLE_SYSTEM_ID if vehicle_id is None else vehicle_id, []),
        message_counts=counts,
        texts=texts,
        bad_frames=bad,
        mission_items=mission_items,
        first_us=first_us,
        last_us=last_us,
    )


def _is_number(value: Any) -> bool:
    """True for a JSON number (not a boolean)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _has_numbers(value: Any, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> bool:
    """True for a JSON object with numbers at the ``required`` keys and any ``optional`` ones."""
    return (
        isinstance(value, dict)
        and all(_is_number(value.get(k)) for k in required)
        and all(_is_number(value[k]) for k in optional if k in value)
    )


def _checked(path: Path, prefix: str, value: Any) -> dict[str, Any]:
    """A simulator text's JSON, of the shape the readers of a Recording use.

    Every text is an object; a config's ``epoch_us`` (if any) an integer and its
    ``environment`` an object; a mission's ``home`` and ``items`` objects with
    numeric positions. RecordedConfigError naming the file and text otherwise.
    """
    name = prefix.strip()
    if not isinstance(value, dict):
        raise RecordedConfigError(f"{path}: {name} text is not a JSON object")
    if prefix == CONFIG_PREFIX:
        epoch = value.get("epoch_us", 0)
        if not (isinstance(epoch, int) and not isinstance(epoch, bool)):
            raise RecordedConfigError(f"{path}: {name} epoch_us {epoch!r} is not an integer")
        if not isinstance(value.get("environment"), dict):
            raise RecordedConfigError(f"{path}: {name} has no environment object")
    elif prefix == MISSION_PREFIX:
        items = value.get("items")
        if not (
            _has_numbers(value.get("home"), ("lat_deg", "lon_deg"), ("alt_msl_m",))
            and isinstance(items, list)
            and all(_has_numbers(i, ("lat_deg", "lon_deg", "alt_m")) for i in items)
        ):
            raise RecordedConfigError(
                f"{path}: {name} text lacks a home or items with numeric positions"
            )
    return value


def _truth(hsq: list[Any], lpn: dict[int, Any]) -> TruthSamples:
    """The truth arrays of the HIL_STATE_QUATERNIONs and their LOCAL_POSITION_NEDs."""
    n = len(hsq)
    local = np.full((n, 3), math.nan)
    for i, m in enumerate(hsq):
        p = lpn.get(m.time_usec // 1000)
        if p is not None:
            local[i] = (p.x, p.y, p.z)
    return TruthSamples(
        time_s=np.array([m.time_usec for m in hsq], dtype=float) / US_PER_S,
        lat_deg=np.array([m.lat for m in hsq], dtype=float) * DEGE7,
        lon_deg=np.array([m.lon for m in hsq], dtype=float) * DEGE7,
        alt_m=np.array([m.alt for m in hsq], dtype=float) * MM,
        quaternion=np.array([m.attitude_quaternion for m in hsq], dtype=float).reshape(n, 4),
        rates_radps=np.array(
            [(m.rollspeed, m.pitchspeed, m.yawspeed) for m in hsq], dtype=float
        ).reshape(n, 3),
        velocity_ned_mps=np.array([(m.vx, m.vy, m.vz) for m in hsq], dtype=float).reshape(n, 3)
        * CM,
        true_airspeed_mps=np.array([m.true_airspeed for m in hsq], dtype=float) * CM,
        north_m=local[:, 0],
        east_m=local[:, 1],
        down_m=local[:, 2],
    )


def telemetry_truth(recording: Recording) -> TruthSamples:
    """The vehicle's own telemetry as truth samples, for a tlog without the simulator's.

    One sample per GLOBAL_POSITION_INT (time_boot_ms, position, velocity), with the
    last ATTITUDE and VFR_HUD airspeed before it (the airspeed the vehicle reports,
    indicated or true); NaN where none came yet. Empty without GLOBAL_POSITION_INT.
    """
    parser = mavlink.MAVLink(None)
    positions: list[Any] = []
    attitude: Any = None
    airspeed = math.nan
    rows: list[tuple[Any, Any, float]] = []
    for _, frame in recording.vehicle_frames:
        try:
            message = parser.decode(bytearray(frame))
        except mavlink.MAVError:
            continue
        kind = message.get_type()
        if kind == "ATTITUDE":
            attitude = message
        elif kind == "VFR_HUD":
            airspeed = float(message.airspeed)
        elif kind == "GLOBAL_POSITION_INT":
            positions.append(message)
            rows.append((message, attitude, airspeed))
    n = len(rows)
    quaternion = np.full((n, 4), math.nan)
    rates = np.full((n, 3), math.nan)
    for i, (_, att, _) in enumerate(rows):
        if att is not None:
            quaternion[i] = frames.euler_to_quaternion(att.roll, att.pitch, att.yaw)
            rates[i] = (att.rollspeed, att.pitchspeed, att.yawspeed)
    nan = np.full(n, math.nan)
    return TruthSamples(
        time_s=np.array([p.time_boot_ms for p, _, _ in rows], dtype=float) * 1e-3,
        lat_deg=np.array([p.lat for p, _, _ in rows], dtype=float) * DEGE7,
        lon_deg=np.array([p.lon for p, _, _ in rows], dtype=float) * DEGE7,
        alt_m=np.array([p.alt for p, _, _ in rows], dtype=float) * MM,
        quaternion=quaternion,
        rates_radps=rates,
        velocity_ned_mps=np.array([(p.vx, p.vy, p.vz) for p, _, _ in rows], dtype=float).reshape(
            n, 3
        )
        * CM,
        true_airspeed_mps=np.array([a for _, _, a in rows], dtype=float),
        north_m=nan,
        east_m=nan.copy(),
        down_m=nan.copy(),
    )
