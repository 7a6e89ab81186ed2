"""Hypothesis properties of the tlog readers on mutated recordings.

A short recorded flight (tests/support/recorded_flight.py, 1 s) is mutated: bits
flipped, bytes put in, taken out or cut off (frames with a now wrong checksum), and
frames rebuilt with random payloads and a right checksum (so they reach what reads
the messages), among them the simulator's own texts (SITL_CONFIG, SITL_MISSION,
SITL_EVENT) carrying any JSON. Then bridge.recording.tlog's ``read_records`` and
``read_messages`` and bridge.recording.reader's ``load_recording`` give their
values or raise the documented errors: TlogError (not a tlog) and
RecordedConfigError (a broken simulator text), both ValueErrors, never anything
else; and what a loaded recording offers (duration, epoch, waypoints, injected
faults, the vehicle's telemetry as truth) is a value too.

Bounded: 100 examples a property, derandomized; ``SITL_FUZZ_EXAMPLES=N`` runs N
from a random seed (tests/support/fuzzing.py).
"""

import contextlib
import json
from typing import Any

import pytest
from fuzzing import fuzz_settings
from hypothesis import event, given
from hypothesis import strategies as st
from recorded_flight import fly_recorded

from bridge.mavlink.dialect import mavlink
from bridge.px4.hil_codec import MessageLayout
from bridge.recording.format import (
    CONFIG_PREFIX,
    PREFIXES,
    SIM_COMPONENT_ID,
    SIM_SYSTEM_ID,
    RecordedConfigError,
    text_chunks,
    world_config_from_json,
)
from bridge.recording.reader import load_recording, telemetry_truth
from bridge.recording.tlog import TIMESTAMP, TlogError, read_messages, read_records

EXAMPLES = 100
SETTINGS = fuzz_settings(EXAMPLES)
DOCUMENTED = (TlogError, RecordedConfigError)
TEXT_ID = 4242  # a STATUSTEXT id for the injected simulator texts


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """The records of a 1 s recorded flight, and its config."""
    path = tmp_path_factory.mktemp("tlog") / "base.tlog"
    fly_recorded(path, 1.0)
    return list(read_records(path)), load_recording(path).config


def reframe(frame: bytes, payload: bytes) -> bytes:
    """``frame`` (unsigned MAVLink 2) with another payload and a right checksum."""
    msgid = int.from_bytes(frame[7:10], "little")
    cls = mavlink.mavlink_map.get(msgid)
    if cls is None or frame[0] != 0xFD:
        return frame
    return MessageLayout(cls).frame(payload or b"\x00", frame[4], frame[5], frame[6])


def sim_text(text: str) -> list[bytes]:
    """The simulator's STATUSTEXT frames of ``text`` (chunked as the recorder chunks)."""
    mav = mavlink.MAVLink(None, srcSystem=SIM_SYSTEM_ID, srcComponent=SIM_COMPONENT_ID)
    chunks = text_chunks(text)
    ident = TEXT_ID if len(chunks) > 1 else 0
    return [
        bytes(mav.statustext_encode(mavlink.MAV_SEVERITY_INFO, c, ident, k).pack(mav))
        for k, c in enumerate(chunks)
    ]


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner),
    max_leaves=8,
)


@st.composite
def replaced(draw: st.DrawFn, value: Any) -> Any:
    """``value`` (JSON) with one of its values, at any depth, replaced by any JSON."""
    if not isinstance(value, dict | list) or not value or draw(st.integers(0, 3)) == 0:
        return draw(json_values)
    if isinstance(value, dict):
        key = draw(st.sampled_from(sorted(value)))
        return {**value, key: draw(replaced(value[key]))}
    k = draw(st.integers(0, len(value) - 1))
    return [*value[:k], draw(replaced(value[k])), *value[k + 1 :]]


@st.composite
def mutated(draw: st.DrawFn, base: tuple[list[tuple[int, bytes]], dict[str, Any]]) -> bytes:
    """A tlog's bytes: the ``base`` records with a few mutations (module docstring)."""
    records, config = list(base[0]), base[1]
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["payload", "text", "json", "config", "drop", "dup"]))
        k = draw(st.integers(0, len(records) - 1))
        stamp, frame = records[k]
        if kind == "config":  # (first: the first config text is the one read)
            text = CONFIG_PREFIX + json.dumps(draw(replaced(config)))
            records[0:0] = [(stamp, f) for f in sim_text(text)]
        elif kind == "payload":
            payload = draw(st.binary(max_size=frame[1] + 8))
            records[k] = (stamp, reframe(frame, payload))
        elif kind in ("text", "json"):
            prefix = draw(st.sampled_from(PREFIXES))
            body = (
                json.dumps(draw(json_values))
                if kind == "json"
                else draw(st.text(alphabet=st.characters(max_codepoint=127), max_size=120))
            )
            records[k : k + 1] = [(stamp, f) for f in sim_text(prefix + body)]
        elif kind == "drop":
            del records[k]
        else:
            records.insert(k, records[k])
        if not records:
            records = [(stamp, frame)]
    data = bytearray(b"".join(TIMESTAMP.pack(t) + f for t, f in records))
    for _ in range(draw(st.integers(0, 3))):  # byte damage: CRCs now wrong, or frames cut
        at = draw(st.integers(0, len(data) - 1))
        damage = draw(st.sampled_from(["flip", "insert", "delete", "cut"]))
        if damage == "flip":
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif damage == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=4))
        elif damage == "delete":
            del data[at : at + draw(st.integers(1, 4))]
        else:
            del data[at:]
        if not data:
            break
    return bytes(data)


def use(recording) -> None:
    """What the report and the replay read of a recording."""
    assert isinstance(recording.duration_s, float)
    assert isinstance(recording.epoch_us, int)
    _ = recording.waypoints()
    _ = recording.injected_faults()
    _ = telemetry_truth(recording)
    if recording.config is not None:
        with contextlib.suppress(RecordedConfigError):
            recording.world_config()


@SETTINGS
@given(st.data())
def test_a_mutated_tlog_loads_or_raises_a_documented_error(base, tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz", numbered=True) / "mutated.tlog"
    path.write_bytes(data.draw(mutated(base)))
    try:
        records = list(read_records(path))
    except TlogError:
        records = None
    try:
        recording = load_recording(path)
    except DOCUMENTED as error:
        event(f"refused: {type(error).__name__}")
        return
    event("loaded")
    assert records is not None and recording.records == len(records)
    use(recording)


@SETTINGS
@given(st.data())
def test_pymavlinks_reader_reads_a_mutated_tlog_or_raises_a_tlog_error(
    base, tmp_path_factory, data
):
    path = tmp_path_factory.mktemp("fuzz", numbered=True) / "mutated.tlog"
    path.write_bytes(data.draw(mutated(base)))
    try:
        for stamp, message in read_messages(path):
            assert isinstance(stamp, int) and message.get_type() != "BAD_DATA"
    except TlogError:
        pass


@SETTINGS
@given(st.data())
def test_a_recorded_config_of_any_shape_is_a_world_or_a_recorded_config_error(base, data):
    key = data.draw(st.sampled_from(sorted(base[1])))
    config = {**base[1], key: data.draw(replaced(base[1][key]))}  # (an object: as loaded)
    try:
        world = world_config_from_json(config)
    except RecordedConfigError:
        return
    assert world.start is not None


# --- what the fuzz found: each failed before its fix -----------------------------------

EPOCH_US = 1_767_225_600_000_000


def write_tlog(path, frames: list[bytes]):
    """A tlog of ``frames``, one record each, 1 ms apart."""
    data = b"".join(TIMESTAMP.pack(EPOCH_US + 1000 * k) + f for k, f in enumerate(frames))
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    "text",
    [
        "SITL_CONFIG true",  # was TypeError (epoch_us)
        "SITL_CONFIG []",  # was AttributeError (world_config)
        'SITL_CONFIG {"epoch_us": "soon", "environment": {}}',  # was ValueError (epoch_us)
        'SITL_CONFIG {"epoch_us": 1e400, "environment": {}}',  # was OverflowError (epoch_us)
        "SITL_EVENT null",  # was AttributeError (injected_faults)
        'SITL_MISSION {"home": {"lat_deg": 35, "lon_deg": -106}, "items": 3}',  # TypeError
        'SITL_MISSION {"items": []}',  # was TypeError (the report's home)
        "SITL_CONFIG " + "[" * 2000 + "]" * 2000,  # was RecursionError
        "SITL_CONFIG " + "9" * 5000,  # was ValueError (Python's int digit limit)
    ],
)
def test_a_simulator_text_of_the_wrong_shape_is_a_recorded_config_error(tmp_path, text):
    path = write_tlog(tmp_path / "shape.tlog", sim_text(text))
    with pytest.raises(RecordedConfigError, match="SITL_"):
        use(load_recording(path))


def test_a_fault_event_that_names_no_fault_is_a_recorded_config_error(tmp_path):
    event = {"kind": "fault", "scheduled": False, "name": "gps_loss", "t_s": [1]}
    path = write_tlog(tmp_path / "fault.tlog", sim_text("SITL_EVENT " + json.dumps(event)))
    recording = load_recording(path)  # (was TypeError: float() of a list)
    with pytest.raises(RecordedConfigError, match="SITL_EVENT"):
        recording.injected_faults()


def test_pymavlinks_reader_failing_on_a_cut_last_record_is_a_tlog_error(tmp_path):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    heartbeat = bytes(mav.heartbeat_encode(1, 3, 0, 0, 0).pack(mav))
    text = bytes(mav.statustext_encode(6, b"cut", 0, 0).pack(mav))
    path = write_tlog(tmp_path / "cut.tlog", [heartbeat, text])
    path.write_bytes(path.read_bytes()[:-2])  # the last record cut, of a type not seen yet
    with pytest.raises(TlogError, match="pymavlink"):  # (was AttributeError from its index)
        list(read_messages(path))
