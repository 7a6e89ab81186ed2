"""``sitl replay``: the physics re-run from a recording, and the stream to a ground station.

Measured: a recording flown with float32 controls replays with a deviation of
exactly 0 m; with float64 controls (recorded as float32) under 1e-3 m over 20 s;
the c172 recorded 2% heavier than the profile it replays with is metres off.
"""

import math
import os
import re
import socket
import subprocess
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from px4_peer import Px4Peer
from pymavlink import mavutil
from recorded_flight import fly_recorded, heavier

from bridge.cli.main import main
from bridge.recording.reader import load_recording
from bridge.recording.replay import ReplayError, check_replay, parse_gcs_url, stream_to_gcs

pytestmark = pytest.mark.process  # sitl processes, a PX4 peer and a ground station

GOLDEN = Path(__file__).parents[2] / "golden" / "c172_circuit.tlog"
MISSIONS = Path(__file__).parents[3] / "missions"
EXPECTED = tomllib.loads((GOLDEN.with_suffix(".toml")).read_text())
DURATION_S = 20.0


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "flight.tlog"
    fly_recorded(path, DURATION_S)
    return path


def test_a_recorded_flight_replays_exactly(flight, capsys):
    result = check_replay(load_recording(flight))
    assert result.steps == result.recorded_steps == 5000
    assert result.samples == result.recorded_samples == 1001
    assert result.millimetre_truth and not result.aircraft_changed and result.ended is None
    assert result.max_position_m == 0.0 and result.max_attitude_rad == 0.0
    assert result.passed(0.0)
    assert main(["replay", str(flight), "--check"]) == 0
    out = capsys.readouterr().out
    assert "position deviation: max 0.000000 m" in out and "PASS: tolerance 1 m" in out


def test_float64_controls_replay_within_a_millimetre(tmp_path):
    path = tmp_path / "f64.tlog"
    fly_recorded(path, DURATION_S, rounded=False, vehicle_frames=False)
    result = check_replay(load_recording(path))
    assert 0.0 < result.max_position_m < 1e-3
    assert result.passed(1e-3)


def test_perturbed_physics_fails_the_check_with_its_deviation(flight, capsys):
    recording = load_recording(flight)

    def one_percent_heavier(config):
        mass = config.aircraft.mass
        return replace(
            config, aircraft=replace(config.aircraft, mass=replace(mass, mass=mass.mass * 1.01))
        )

    result = check_replay(recording, configure=one_percent_heavier)
    assert result.aircraft_changed
    assert result.max_position_m > 1.0  # measured 3.8 m after 20 s
    assert not result.passed(1.0)
    text = "\n".join(result.lines(1.0))
    assert "FAIL: tolerance 1 m" in text and "aircraft profile's numbers differ" in text


def test_a_flight_recorded_heavier_fails_sitl_replay_check(tmp_path, capsys):
    path = tmp_path / "heavy.tlog"
    fly_recorded(path, DURATION_S, aircraft=heavier(1.02), vehicle_frames=False)
    assert main(["replay", str(path), "--check"]) == 1
    out = capsys.readouterr().out
    worst = float(out.split("position deviation: max ")[1].split(" m")[0])
    assert worst > 1.0
    assert "FAIL" in out
    assert main(["replay", str(path), "--check", "--tolerance-m", "1000"]) == 0


def test_the_golden_recording_replays_within_its_expected_tolerance():
    expected = EXPECTED["replay"]
    recording = load_recording(GOLDEN)
    assert GOLDEN.stat().st_size < 1_000_000
    result = check_replay(recording)
    assert result.steps == expected["steps"] and result.samples == expected["truth_samples"]
    assert result.duration_s == pytest.approx(expected["duration_s"])
    assert result.max_position_m <= expected["tolerance_m"], "\n".join(result.lines(0.01))
    assert result.passed(expected["tolerance_m"])
    flight = EXPECTED["flight"]
    assert recording.config["aircraft"] == flight["aircraft"]
    reached = [e["seq"] for e in recording.events if e["kind"] == "reached"]
    assert reached == flight["reached"]
    assert len(recording.injected_faults()) == flight["injected_faults"]
    assert len(recording.config["faults"]) == flight["scheduled_faults"]


def test_the_injected_fault_is_part_of_the_replay():
    recording = load_recording(GOLDEN)
    recording.events = [e for e in recording.events if e.get("scheduled", True)]
    result = check_replay(recording)
    assert result.max_position_m > 0.1  # the ground station's wind change left out


def test_sitl_replay_check_of_the_golden_recording_as_a_process():
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "bridge.cli",
            "replay",
            str(GOLDEN),
            "--check",
            "--tolerance-m",
            str(EXPECTED["replay"]["tolerance_m"]),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "replayed 4000/4000 steps" in done.stdout


def test_bad_input_is_refused_with_exit_2(tmp_path, capsys):
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 8 + b"not mavlink")
    assert main(["replay", str(junk), "--check"]) == 2
    assert "junk.tlog: record at byte 0" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "none.tlog"), "--check"]) == 2
    assert "no such file" in capsys.readouterr().err
    # a tlog of someone else's (no SITL_CONFIG): nothing to re-run
    plain = tmp_path / "plain.tlog"
    mav = mavutil.mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    plain.write_bytes(b"\x00" * 8 + mav.heartbeat_encode(1, 3, 0, 0, 4, 3).pack(mav))
    assert main(["replay", str(plain), "--check"]) == 2
    assert "no SITL_CONFIG" in capsys.readouterr().err
    assert main(["replay", str(GOLDEN), "--gcs", "localhost:14550"]) == 2
    assert "bad ground-station URL" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["replay", str(GOLDEN)])  # --check or --gcs


def _listener():
    """A pymavlink ground station on an ephemeral UDP port: (connection, port)."""
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=245)
    return gcs, gcs.port.getsockname()[1]


def _receive(gcs, count, timeout_s=30.0):
    got = []
    deadline = time.monotonic() + timeout_s
    while len(got) < count and time.monotonic() < deadline:
        message = gcs.recv_match(blocking=True, timeout=0.5)
        if message is not None and message.get_type() != "BAD_DATA":
            got.append(message)
    return got


def test_replay_gcs_streams_the_vehicles_frames_at_the_recorded_pace(flight):
    recording = load_recording(flight)
    expected = recording.vehicle_frames
    assert len(expected) == 20  # 1 Hz heartbeats over 20 s
    gcs, port = _listener()
    try:
        start = time.monotonic()
        sent = stream_to_gcs(recording, f"udpout:127.0.0.1:{port}", speed=100.0)
        elapsed = time.monotonic() - start
        got = _receive(gcs, sent)
    finally:
        gcs.close()
    assert sent == len(expected)
    assert [m.get_msgbuf() for m in got] == [bytes(f) for _, f in expected]
    span_s = (expected[-1][0] - expected[0][0]) / 1e6
    assert elapsed >= 0.9 * span_s / 100.0  # paced: 19 s of flight at 100 x


def test_replay_gcs_without_vehicle_frames_streams_telemetry_of_the_truth(tmp_path):
    path = tmp_path / "novehicle.tlog"
    fly_recorded(path, 2.0, vehicle_frames=False, truth_rate_hz=10.0)
    recording = load_recording(path)
    gcs, port = _listener()
    try:
        assert (
            main(["replay", str(path), "--gcs", f"udpout:127.0.0.1:{port}", "--speed", "max"]) == 0
        )
        got = _receive(gcs, 3 + 3 * 21)  # heartbeats at 0, 1, 2 s; 3 per truth sample
    finally:
        gcs.close()
    kinds = [m.get_type() for m in got]
    assert kinds.count("HEARTBEAT") == 3 and kinds.count("GLOBAL_POSITION_INT") == 21
    last = [m for m in got if m.get_type() == "GLOBAL_POSITION_INT"][-1]
    assert last.lat == round(recording.truth.lat_deg[-1] * 1e7)
    assert last.alt == round(recording.truth.alt_m[-1] * 1e3)
    heartbeat = next(m for m in got if m.get_type() == "HEARTBEAT")
    assert heartbeat.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert all(m.get_srcSystem() == 1 for m in got)


def test_gcs_urls_are_checked():
    assert parse_gcs_url("udpout:127.0.0.1:14550") == "udpout:127.0.0.1:14550"
    for bad in ("127.0.0.1:14550", "udpout:127.0.0.1", "udpout:h:0", "ftp:h:21"):
        with pytest.raises(ValueError, match="bad ground-station URL"):
            parse_gcs_url(bad)
    with pytest.raises(ValueError, match="speed"):
        stream_to_gcs(load_recording(GOLDEN), "udpout:127.0.0.1:9", speed=0.0)


def test_a_recording_without_truth_cannot_be_replayed(tmp_path):
    from recorded_flight import flight_loop

    from bridge.recording.recorder import TlogRecorder

    path = tmp_path / "empty.tlog"
    TlogRecorder(path, flight_loop().world.config).close()
    with pytest.raises(ReplayError, match="no recorded controls or truth"):
        check_replay(load_recording(path))


def _px4_outputs(k: int) -> list[float]:
    """PX4 airframe 1030's outputs (tests/bridge/px4/test_link.py): a slow roll doublet,
    70% thrust."""
    roll = 0.2 * math.sin(k / 150.0)
    out = [0.0] * 16
    out[2], out[4], out[5], out[6], out[7] = 0.05, 0.7, -roll, roll, 0.02
    return out


def test_a_px4_run_records_and_replays_exactly(tmp_path):
    path = tmp_path / "px4.tlog"
    cmd = [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "px4", "--port", "0"]
    args = ["--air-start", "--speed", "max", "--duration", "4", "--lockstep-timeout", "5"]
    env = {k: v for k, v in os.environ.items() if k != "PX4_SIM_SPEED_FACTOR"}
    sim = subprocess.Popen(
        [*cmd, *args, "--record", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        lines = [sim.stdout.readline(), sim.stdout.readline()]
        match = re.search(r"listening for PX4 on 127\.0\.0\.1:(\d+)", "".join(lines))
        assert match, lines
        peer = Px4Peer(int(match.group(1)), armed=True, outputs=_px4_outputs)
        peer.start()
        peer.run(sensors=10_000)
        peer.close()
        out, err = sim.communicate(timeout=120)
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.communicate()
    assert sim.returncode == 0, out + err
    assert f"recording to {path}" in "".join(lines) + out
    recording = load_recording(path)
    assert recording.config["autopilot"] == "px4"
    assert len(recording.controls) == 1000  # 4 s at 250 Hz
    assert recording.controls[-1, 3] == pytest.approx(0.7, abs=1e-6)  # throttle
    assert abs(recording.controls[:, 0]).max() > 0.1  # the roll doublet on the ailerons
    result = check_replay(recording)
    assert result.steps == 1000 and result.samples == 201
    assert result.max_position_m == 0.0, "\n".join(result.lines(0.0))


def test_sitl_fly_record_replays_exactly(tmp_path, capsys):
    """The built-in runner's --record: the vehicle's frames, the truth, an exact replay."""
    path = tmp_path / "fly.tlog"
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the ground station's port
    sink.bind(("127.0.0.1", 0))
    try:
        status = main(
            [
                "fly",
                "--mission",
                str(MISSIONS / "book-scenario.plan"),
                "--speed",
                "max",
                "--duration",
                "10",
                "--seed",
                "2",
                "--fail",
                "wind=8/300@5",
                "--gcs",
                f"udpout:127.0.0.1:{sink.getsockname()[1]}",
                "--sdk",
                "none",
                "--record",
                str(path),
            ]
        )
    finally:
        sink.close()
    assert status != 2, capsys.readouterr()
    recording = load_recording(path)
    assert len(recording.controls) == 2500
    # the vehicle's: 1 Hz, of wall time at --speed max (bridge.vehicle.streams)
    assert recording.message_counts["HEARTBEAT"] >= 1
    assert recording.vehicle_frames and recording.missions
    faults = [e for e in recording.events if e["kind"] == "fault"]
    assert [(f["name"], f["value"], f["scheduled"]) for f in faults] == [
        ("wind", [8.0, 300.0], True)
    ]
    result = check_replay(recording)
    assert result.steps == 2500 and result.max_position_m == 0.0


def test_a_crash_is_recorded_and_replays_into_the_same_crash(tmp_path):
    """The runner stops at a crash without serving it: close() records the last step."""
    from recorded_flight import EPOCH_US, flight_loop

    from bridge.recording.recorder import TlogRecorder
    from sitl.model.state import Controls

    loop = flight_loop()
    loop.autopilot.update = lambda estimate, dt_s: Controls(elevator=-1.0, throttle=1.0)
    path = tmp_path / "crash.tlog"
    recorder = TlogRecorder(path, loop, epoch_us=EPOCH_US)
    while loop.step():  # the sitl fly runner's loop
        recorder.after_step(loop)
    recorder.close()
    assert loop.error.startswith("CrashError")
    recording = load_recording(path)
    crashes = [e for e in recording.events if e["kind"] == "crash"]
    assert len(crashes) == 1 and crashes[0]["t_s"] == pytest.approx(loop.time_s)
    assert len(recording.controls) == loop.world.simulation.steps
    result = check_replay(recording)
    assert result.ended.startswith("CrashError") and result.recording_crashed
    assert result.steps == len(recording.controls) - 1
    assert result.max_position_m == 0.0 and result.passed(0.0)
