"""The tlog format and the recorder: records, frames, texts, and pymavlink's own tools.

A recorded 10 s flight (tests/support/recorded_flight.py) at 250 Hz with 50 Hz truth and
1 Hz synthetic vehicle frames: 2500 HIL_ACTUATOR_CONTROLS, 501 truth samples.
"""

import itertools
import json
import os
import re
import shutil
import struct
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink
from recorded_flight import EPOCH_US, fly_recorded

from bridge.recording.format import (
    CONFIG_PREFIX,
    SIM_COMPONENT_ID,
    TextAssembler,
    config_to_json,
    text_chunks,
    world_config_from_json,
)
from bridge.recording.reader import load_recording
from bridge.recording.recorder import TlogRecorder
from bridge.recording.tlog import TlogError, TlogWriter, read_messages, read_records
from sitl.model.state import Controls

DURATION_S = 10.0
STEPS = 2500


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("tlog") / "flight.tlog"
    loop, recorder, sent = fly_recorded(path, DURATION_S)
    return path, loop, recorder, sent


def test_records_are_big_endian_microseconds_and_raw_frames(tmp_path):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = [mav.heartbeat_encode(1, 3, 0, 0, 4, 3).pack(mav) for _ in range(3)]
    path = tmp_path / "a.tlog"
    with TlogWriter(path) as writer:
        for i, frame in enumerate(frames):
            writer.write(frame, EPOCH_US + i * 250_000)
    data = path.read_bytes()
    assert data[:8] == struct.pack(">Q", EPOCH_US)
    assert data[8 : 8 + len(frames[0])] == frames[0]
    assert len(data) == sum(8 + len(f) for f in frames)
    assert list(read_records(path)) == [(EPOCH_US + i * 250_000, f) for i, f in enumerate(frames)]
    got = [(t, m.get_type(), m.get_srcSystem()) for t, m in read_messages(path)]
    assert got == [(EPOCH_US + i * 250_000, "HEARTBEAT", 1) for i in range(3)]


def test_a_broken_tlog_is_refused_naming_the_file_and_offset(tmp_path):
    mav = mavlink.MAVLink(None)
    frame = mav.heartbeat_encode(1, 3, 0, 0, 4, 3).pack(mav)
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(struct.pack(">Q", EPOCH_US) + frame + struct.pack(">Q", EPOCH_US) + frame[:5])
    with pytest.raises(TlogError, match=rf"cut\.tlog: record at byte {8 + len(frame)}.*cut short"):
        list(read_records(cut))
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"this is not a telemetry log at all")
    with pytest.raises(TlogError, match=r"junk\.tlog: record at byte 0: .*start byte 0x6E"):
        load_recording(junk)


def test_hand_framed_actuator_controls_are_pymavlinks_bytes(tmp_path, recorded):
    _, loop, _, _ = recorded
    recorder = TlogRecorder(tmp_path / "x.tlog", loop.world.config, epoch_us=EPOCH_US)
    reference = mavlink.MAVLink(None, srcSystem=1, srcComponent=SIM_COMPONENT_ID)
    cases = [
        Controls(0.25, -0.125, 0.0, 0.75, 0.0),
        Controls(0.0, 0.0, 0.0, 0.0, 0.0),  # every control 0: one payload byte kept
        Controls(-1.0, 1.0, -0.5, 1.0, 1.0),
        Controls(-0.0, 0.0, 0.0, 0.5, 0.0),
    ]
    for k, controls in enumerate(cases):
        recorder._controls(k * 4000, controls)
        channels = [controls.aileron, controls.elevator, controls.rudder, controls.throttle]
        channels += [controls.brake] + [0.0] * 11
        reference.seq = k
        expected = reference.hil_actuator_controls_encode(k * 4000, channels, 0, 0).pack(reference)
        reference.seq = k
        assert list(read_records_of(recorder))[-1] == expected
    recorder.close()


def read_records_of(recorder):
    recorder._writer.flush()
    return [frame for _, frame in read_records(recorder.path)]


def test_the_recorded_flight_holds_config_controls_truth_events_and_frames(recorded):
    path, loop, recorder, sent = recorded
    recording = load_recording(path)
    assert recording.bad_frames == 0
    assert recording.message_counts["HIL_ACTUATOR_CONTROLS"] == STEPS == recorder.steps
    assert recording.message_counts["HIL_STATE_QUATERNION"] == 501  # 0..10 s at 50 Hz
    assert recording.message_counts["LOCAL_POSITION_NED"] == 501
    assert recording.message_counts["HEARTBEAT"] == 2 * len(sent) == 20
    # the config rebuilds the world that flew, floats exact
    config = recording.world_config()
    assert config == loop.world.config.__class__(**{**loop.world.config.__dict__, "sensors": None})
    assert recording.config["epoch_us"] == EPOCH_US
    assert recording.config["truth_rate_hz"] == 50.0
    # controls at each step's start, float32-exact, the last one the loop's last
    assert recording.controls_time_s[0] == 0.0
    assert recording.controls_time_s[-1] == pytest.approx(DURATION_S - 0.004, abs=1e-9)
    last = loop.controls
    assert tuple(recording.controls[-1]) == (
        last.aileron,
        last.elevator,
        last.rudder,
        last.throttle,
        last.brake,
    )
    # truth: the last sample is the loop's world now, to float32 / degE7
    truth = recording.truth
    state = loop.world.simulation.state
    assert truth.time_s[-1] == pytest.approx(DURATION_S, abs=1e-9)
    assert truth.north_m[-1] == pytest.approx(state.north_m, abs=1e-3)
    assert truth.lat_deg[-1] == pytest.approx(loop.world.simulation.truth().lat_deg, abs=1e-7)
    assert truth.north_m[-1] > 400.0  # 10 s at 44 m/s, heading north
    # the vehicle's frames are stamped with the simulated time they were sent at
    vehicle = recording.vehicle_frames
    assert [f for _, f in vehicle] == [f for _, f in sent]
    assert [s - EPOCH_US for s, _ in vehicle] == [round(t * 1e6) for t, _ in sent]
    # events and the mission
    kinds = [(e["source"], e["kind"]) for e in recording.events]
    assert ("autopilot", "mode") in kinds
    assert len(recording.missions) == 1
    assert len(recording.missions[0]["items"]) == 2
    assert recording.missions[0]["home"]["lat_deg"] == 35.1452


def test_record_timestamps_never_go_back_and_map_to_simulated_time(recorded):
    path, *_ = recorded
    stamps = [t for t, _ in read_records(path)]
    assert all(b >= a for a, b in itertools.pairwise(stamps))
    assert stamps[0] == EPOCH_US
    assert stamps[-1] - EPOCH_US == round(DURATION_S * 1e6)


def test_long_texts_are_chunked_statustexts_that_join_back():
    for length in (1, 49, 50, 51, 100, 1234):
        text = "x" * length
        chunks = text_chunks(text)
        assert all(len(c) <= 50 for c in chunks) and len(chunks[-1]) < 50
        joiner = TextAssembler()
        results = [joiner.add(1, 51, c, 7) for c in chunks]
        assert results[:-1] == [None] * (len(chunks) - 1)
        assert results[-1].rstrip() == text


def test_config_json_round_trips_exactly(recorded):
    _, loop, _, _ = recorded
    config = loop.world.config
    text = config_to_json(config)
    rebuilt = world_config_from_json(json.loads(text))
    assert rebuilt.start == config.start  # every float bit for bit
    assert rebuilt.simulation == config.simulation
    assert rebuilt.steady_wind == config.steady_wind
    assert rebuilt.seed == config.seed and rebuilt.turbulence == config.turbulence


def _mavlogdump() -> list[str]:
    script = shutil.which("mavlogdump.py", path=str(Path(sys.executable).parent))
    assert script is not None, "mavlogdump.py is installed with pymavlink"
    return [sys.executable, script]


@pytest.mark.process
def test_mavlogdump_reads_every_message(recorded):
    path, *_ = recorded
    done = subprocess.run(
        [*_mavlogdump(), str(path)], capture_output=True, text=True, timeout=120, check=True
    )
    types = Counter(re.findall(r"^\S+ \S+: (\w+) \{", done.stdout, flags=re.MULTILINE))
    assert types == load_recording(path).message_counts
    assert types["HIL_ACTUATOR_CONTROLS"] == STEPS
    assert CONFIG_PREFIX.strip() in done.stdout


@pytest.mark.process
def test_mavlogdump_filters_and_shows_the_truth(recorded):
    path, *_ = recorded
    done = subprocess.run(
        [*_mavlogdump(), "--types", "HIL_STATE_QUATERNION", "--format", "csv", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    lines = done.stdout.strip().splitlines()
    assert lines[0].startswith("timestamp,")
    assert len(lines) == 1 + 501
    assert lines[0].split(",")[1] == "HIL_STATE_QUATERNION.time_usec"
    stamp, time_usec = lines[-1].split(",")[:2]
    assert int(time_usec) == round(DURATION_S * 1e6)
    assert float(stamp) == pytest.approx(EPOCH_US / 1e6 + DURATION_S, abs=1e-5)
