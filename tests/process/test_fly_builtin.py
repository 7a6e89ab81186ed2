"""``sitl fly`` with the built-in autopilot, run as a real process (and its parts).

Short missions near Albuquerque (KABQ field, 1632 m) written to a temporary
directory: a 1.5 km square at 300-350 m above the field then RTL (about 150 s of
simulated time, a few seconds at --speed max), and one whose second waypoint is
under the ground (a crash). Exit status as bridge/run/summary.py documents.
Without a mission the vehicle serves ground stations until a signal; the MAVSDK
mission script (missions/scripts/fly_plan.py, the real mavsdk package) flies a plan
against it over loopback UDP on an ephemeral port.
"""

import importlib.util
import json
import math
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tlog_end import recorded_until_s

from bridge.cli.main import main
from bridge.run.builtin import (
    BuiltinRequest,
    MissionPlan,
    build_loop,
    endpoint_with_bind,
    mission_heading_deg,
    run,
    starts_on_runway,
)
from bridge.run.summary import (
    EXIT_STATUS,
    Outcome,
    decide_outcome,
    expected_items,
)
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import save_mission
from sitl.autopilot.mission.mission_file import MissionFile
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft

HOME = LocalFrame(35.0844, -106.6504, 1632.0)
SIDE_M = 1500.0
# Every test process ends within this much wall time [s] or the test fails
# (a guard against a hang, not a speed test).
PROCESS_TIMEOUT_S = 240.0
SITL = [sys.executable, "-m", "bridge.cli"]


def waypoint(north_m: float, east_m: float, alt_m: float) -> MissionItem:
    lat, lon = HOME.to_geodetic(north_m, east_m)
    return MissionItem.waypoint(round(lat, 7), round(lon, 7), alt_m)


SQUARE = (
    waypoint(SIDE_M, 0.0, 300.0),
    waypoint(SIDE_M, SIDE_M, 300.0),
    waypoint(0.0, SIDE_M, 350.0),
    MissionItem(Command.NAV_RETURN_TO_LAUNCH),
)
INTO_THE_GROUND = (
    waypoint(800.0, 0.0, 40.0),
    waypoint(3000.0, 0.0, -100.0),  # 100 m below the field
    MissionItem(Command.NAV_RETURN_TO_LAUNCH),
)


def write_plan(path: Path, items: tuple[MissionItem, ...]) -> Path:
    save_mission(path, MissionFile(items=items, home=(HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m)))
    return path


def sitl_fly(*args: str, check: int | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``sitl fly ARGS`` to its end (no MAVLink link unless asked for)."""
    done = subprocess.run(
        [*SITL, "fly", *args],
        capture_output=True,
        text=True,
        timeout=PROCESS_TIMEOUT_S,
        env={**os.environ, "COLUMNS": "100"},
    )
    if check is not None:
        assert done.returncode == check, done.stdout + done.stderr
    return done


@pytest.fixture(scope="module")
def square(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_plan(tmp_path_factory.mktemp("missions") / "square.plan", SQUARE)


@pytest.fixture(scope="module")
def completed(square: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict]:
    summary = tmp_path_factory.mktemp("out") / "summary.json"
    done = sitl_fly(
        "--mission", str(square), "--speed", "max", "--no-mavlink", "--seed", "3",
        "--summary", str(summary), check=0,
    )  # fmt: skip
    return done.stdout, json.loads(summary.read_text())


def test_a_completed_mission_exits_0_and_its_summary_has_the_figures(completed):
    stdout, s = completed
    assert s["outcome"] == "completed" and s["exit_status"] == 0
    assert s["end_state"] == "loitering over home"
    assert s["items_total"] == 3 and s["items_reached"] == [0, 1, 2] and s["items_missing"] == []
    assert s["start"] == "air" and s["aircraft"] == "c172" and s["seed"] == 3
    # the square's path from home: 3 sides, then back to the circle about home
    assert 3 * SIDE_M < s["distance_flown_m"] < 6 * SIDE_M
    assert 90.0 < s["sim_time_s"] < 400.0
    assert s["steps"] == round(s["sim_time_s"] / 0.004)
    assert s["speedup"] == pytest.approx(s["sim_time_s"] / s["wall_time_s"])  # (not a limit)
    assert 0.0 < s["cross_track_rms_m"] <= s["cross_track_max_m"] < 20.0
    # the 50 m climb to the third waypoint is in the altitude error (a step command)
    assert 0.0 < s["alt_error_rms_m"] < 20.0 and 40.0 < s["alt_error_max_m"] < 60.0
    assert s["airspeed_error_max_mps"] < 5.0
    kinds = [e["kind"] for e in s["events"]]
    assert kinds.count("reached") == 3 and "rtl" in kinds
    assert s["settings"]["speed"] is None  # max
    # the table and the plain progress lines
    assert "sitl fly: completed (exit 0)" in stdout
    assert "3 of 3: 0, 1, 2" in stdout
    assert "waypoint 1 reached" in stdout
    assert " km to go " in stdout  # a plain progress line (stdout is not a terminal)


def test_the_same_seed_flies_the_same_mission(completed, square, tmp_path):
    _, first = completed
    summary = tmp_path / "again.json"
    sitl_fly(
        "--mission", str(square), "--speed", "max", "--no-mavlink", "--seed", "3",
        "--duration", "40", "--summary", str(summary), check=EXIT_STATUS[Outcome.TIMEOUT],
    )  # fmt: skip
    again = json.loads(summary.read_text())
    assert again["outcome"] == "timeout" and again["sim_time_s"] == pytest.approx(40.0)
    assert again["items_reached"] == [0]  # the first waypoint is 1.5 km away: reached at ~28 s
    assert again["items_missing"] == [1, 2]
    first_reach = next(e for e in first["events"] if e["kind"] == "reached")
    again_reach = next(e for e in again["events"] if e["kind"] == "reached")
    assert again_reach == first_reach  # bit for bit: same time, same distance


def test_a_crash_exits_1_and_names_it(tmp_path):
    plan = write_plan(tmp_path / "crash.plan", INTO_THE_GROUND)
    summary = tmp_path / "crash.json"
    done = sitl_fly(
        "--mission", str(plan), "--speed", "max", "--no-mavlink", "--summary", str(summary),
        check=1,
    )  # fmt: skip
    s = json.loads(summary.read_text())
    assert s["outcome"] == "crashed" and s["exit_status"] == 1
    assert "crash" in s["error"] and s["items_reached"] == [0] and s["items_missing"] == [1]
    assert s["sim_time_s"] < 60.0
    assert "sitl fly: crashed (exit 1)" in done.stdout


def test_a_failsafe_exits_4(square, tmp_path):
    """The GPS lost at 10 s: the autopilot's GPS failsafe holds heading; exit 4."""
    summary = tmp_path / "failsafe.json"
    sitl_fly(
        "--mission", str(square), "--speed", "max", "--no-mavlink", "--duration", "20",
        "--fail", "gps-loss@10", "--summary", str(summary), check=4,
    )  # fmt: skip
    s = json.loads(summary.read_text())
    assert s["outcome"] == "failsafe" and s["exit_status"] == 4
    failsafes = [e for e in s["events"] if e["kind"] == "failsafe"]
    assert failsafes and failsafes[0]["time_s"] == pytest.approx(10.0, abs=0.5)
    assert s["settings"]["faults"] == ["gps-loss@10"]


def test_a_malformed_mission_file_is_refused_with_exit_2_naming_it(tmp_path):
    plan = write_plan(tmp_path / "bad.plan", SQUARE)
    data = json.loads(plan.read_text())
    data["mission"]["items"][1]["params"][4] = 123.0  # latitude out of range
    plan.write_text(json.dumps(data))
    done = sitl_fly("--mission", str(plan), "--speed", "max", "--no-mavlink", check=2)
    assert str(plan) in done.stderr and "mission.items[1]" in done.stderr
    assert done.stdout == ""  # refused before anything flew
    missing = sitl_fly("--mission", str(tmp_path / "none.plan"), "--no-mavlink", check=2)
    assert "none.plan" in missing.stderr and "no such file" in missing.stderr


def _refused(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """Run ``sitl fly ARGS`` in-process: it must exit 2; its stderr."""
    try:
        status = main(["fly", *args])
    except SystemExit as exit_:  # argparse's refusals
        status = exit_.code
    assert status == 2
    return capsys.readouterr().err


def test_bad_options_and_the_other_autopilots_options_are_refused(square, capsys):
    err = _refused(capsys, "--mission", str(square), "--port", "4560")
    assert "--port" in err and "px4" in err
    err = _refused(capsys, "--autopilot", "px4", "--mission", str(square))
    assert "--mission" in err
    assert "wind" in _refused(capsys, "--wind", "5@400")
    err = _refused(capsys, "--mission", str(square), "--speed", "fast")
    assert "--speed" in err and "'fast'" in err
    assert "--sysid" in _refused(capsys, "--sysid", "0")
    assert "--duration" in _refused(capsys, "--mission", str(square), "--duration", "-5")


def _wait_for_line(process: subprocess.Popen, text: str) -> list[str]:
    """Lines of the process's stdout up to and including the one containing ``text``."""
    lines = []
    assert process.stdout is not None
    for line in process.stdout:
        lines.append(line)
        if text in line:
            return lines
    raise AssertionError(f"{text!r} never printed: {''.join(lines)}")


def _latest_time_boot_s(gcs: socket.socket) -> float:
    """The newest time_boot_ms [s, simulated] in the vehicle's datagrams waiting on ``gcs``."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    latest = 0.0
    gcs.setblocking(False)
    try:
        while True:
            try:
                data = gcs.recv(65536)
            except BlockingIOError:
                return latest
            for message in parser.parse_buffer(data) or []:
                if hasattr(message, "time_boot_ms"):
                    latest = max(latest, message.time_boot_ms / 1e3)
    finally:
        gcs.setblocking(True)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_without_a_mission_a_signal_shuts_down_cleanly(tmp_path, signum):
    """Serve ground stations at real time until a signal: exit 0, summary and recording.

    The recording reads to the end (pymavlink) and reaches the newest simulated
    time the ground station was sent before the signal, less 0.5 s at most.
    """
    summary = tmp_path / "served.json"
    args = ["--speed", "1", "--summary", str(summary)]
    gcs = None
    if importlib.util.find_spec("bridge.vehicle.vehicle") is None:
        args.append("--no-mavlink")
    else:  # wait for the vehicle's first datagram on our own ephemeral port
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gcs.bind(("127.0.0.1", 0))
        gcs.settimeout(PROCESS_TIMEOUT_S)
        port = gcs.getsockname()[1]
        args += ["--gcs", f"udpout:127.0.0.1:{port}", "--sdk", f"udpout:127.0.0.1:{port}"]
    record = None
    if importlib.util.find_spec("bridge.recording.recorder") is not None:
        record = tmp_path / "served.tlog"
        args += ["--record", str(record)]
    process = subprocess.Popen(
        [*SITL, "fly", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    seen_s = 0.0
    try:
        _wait_for_line(process, "sitl: flying ground stations")
        if gcs is not None:
            assert gcs.recv(4096)  # the vehicle is on the network
            while seen_s < 1.0:  # a second flown, then what it was last sent
                gcs.recv(1, socket.MSG_PEEK)
                seen_s = _latest_time_boot_s(gcs)
        process.send_signal(signum)
        out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        process.kill()
        process.wait()
        if gcs is not None:
            gcs.close()
    assert process.returncode == 0, out + err
    assert "Traceback" not in err, err
    assert "sitl fly: served (exit 0)" in out
    s = json.loads(summary.read_text())
    assert s["outcome"] == "served" and s["reason"] == "stopped" and s["start"] == "runway"
    assert s["items_total"] == 0 and s["sim_time_s"] > 0.0
    if record is not None:
        assert recorded_until_s(record) >= seen_s - 0.5  # whole, read to the end


def test_a_signal_during_a_mission_ends_it_as_interrupted(square, tmp_path):
    """Ctrl-C while a mission flies: exit 130, the summary written, nothing lost."""
    summary = tmp_path / "interrupted.json"
    process = subprocess.Popen(
        [*SITL, "fly", "--mission", str(square), "--speed", "1", "--no-mavlink",
         "--summary", str(summary)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        _wait_for_line(process, "mode AUTO (start)")  # flying the mission
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        process.kill()
        process.wait()
    assert process.returncode == EXIT_STATUS[Outcome.INTERRUPTED] == 130, out + err
    s = json.loads(summary.read_text())
    assert s["outcome"] == "interrupted" and s["items_total"] == 3
    assert s["sim_time_s"] >= 1.0 and s["items_missing"] == [0, 1, 2]
    assert "sitl fly: interrupted (exit 130)" in out


# --- the parts, in-process


def test_the_start_is_chosen_from_the_mission():
    assert not starts_on_runway(SQUARE)
    takeoff = (MissionItem(Command.NAV_TAKEOFF, alt_m=100.0), *SQUARE)
    assert starts_on_runway(takeoff)
    assert starts_on_runway((MissionItem(Command.DO_CHANGE_SPEED, param2=40.0), *takeoff))
    assert mission_heading_deg(SQUARE, HOME) == pytest.approx(0.0, abs=1e-6)
    east = (waypoint(0.0, 0.0, 100.0), waypoint(0.0, 2000.0, 100.0))
    assert mission_heading_deg(east, HOME) == pytest.approx(90.0, abs=1e-6)  # skips home
    assert expected_items(takeoff) == (0, 1, 2, 3)  # NAV items but RTL


def test_an_air_start_is_trimmed_at_the_first_waypoint_over_home():
    mission = MissionPlan(SQUARE, HOME, "square")
    loop, start = build_loop(BuiltinRequest(aircraft=load_aircraft("c172"), mission=mission))
    truth = loop.truth
    assert not start.runway and loop.autopilot.armed
    assert truth.alt_msl_m == pytest.approx(HOME.alt_msl_m + 300.0, abs=1e-6)
    assert math.dist(HOME.to_ne(truth.lat_deg, truth.lon_deg), (0.0, 0.0)) < 1e-3
    assert truth.true_airspeed_mps == pytest.approx(loop.params.cruise_airspeed_mps, abs=1e-6)
    _, ve, vd = truth.velocity_ned_mps
    assert ve == pytest.approx(0.0, abs=1e-6) and abs(vd) < 1e-3  # heading north, level


def test_without_a_mission_the_vehicle_waits_disarmed_on_the_runway():
    loop, start = build_loop(BuiltinRequest(aircraft=load_aircraft("c172")))
    assert start.runway and not loop.autopilot.armed
    for _ in range(500):  # 2 s
        assert loop.step()
    truth = loop.truth
    assert math.hypot(*truth.velocity_ned_mps[:2]) < 0.1  # brakes on, engine idle


def test_the_controls_flown_are_float32():
    assert Controls(aileron=0.1, throttle=1.0 / 3.0).float32().aileron == float(np.float32(0.1))
    mission = MissionPlan(SQUARE, HOME, "square")
    loop, _ = build_loop(BuiltinRequest(aircraft=load_aircraft("c172"), mission=mission))
    for _ in range(400):
        loop.step()
    assert loop.active
    flown = loop.world.simulation.controls
    for value in (flown.aileron, flown.elevator, flown.rudder, flown.throttle):
        assert value == float(np.float32(value))
    assert flown.elevator != 0.0 and flown.throttle > 0.0


def test_outcomes_in_their_order_of_precedence():
    def outcome(**changes: bool | str | None) -> Outcome:
        base = dict(
            has_mission=True,
            crashed=False,
            interrupted=False,
            end_state=None,
            failsafe=False,
            all_reached=False,
        )
        return decide_outcome(**{**base, **changes})[0]

    assert outcome() is Outcome.TIMEOUT
    assert outcome(end_state="landed", all_reached=True) is Outcome.COMPLETED
    assert outcome(end_state="landed") is Outcome.INCOMPLETE
    assert outcome(end_state="landed", all_reached=True, failsafe=True) is Outcome.FAILSAFE
    assert outcome(crashed=True, failsafe=True) is Outcome.CRASHED
    assert outcome(interrupted=True) is Outcome.INTERRUPTED
    assert outcome(has_mission=False, interrupted=True) is Outcome.SERVED
    assert outcome(has_mission=False, crashed=True) is Outcome.CRASHED
    codes = {EXIT_STATUS[o] for o in Outcome}
    assert 2 not in codes  # 2 stays the CLI's bad-input status
    assert EXIT_STATUS[Outcome.COMPLETED] == EXIT_STATUS[Outcome.SERVED] == 0


def test_pacing_holds_the_flight_to_the_speed_asked_for(tmp_path):
    """2 s of simulated time at 4x real time take at least 0.5 s of wall time."""
    mission = MissionPlan(SQUARE, HOME, "square")
    request = BuiltinRequest(
        aircraft=load_aircraft("c172"), mission=mission, speed=4.0, duration_s=2.0
    )
    report = run(request, out=open(os.devnull, "w"))  # noqa: SIM115
    assert report.outcome == "timeout" and report.sim_time_s == pytest.approx(2.0)
    assert report.wall_time_s >= 0.5 - 0.01


def test_listening_endpoints_take_the_bind_address():
    assert endpoint_with_bind("udpin:14550", "0.0.0.0") == "udpin:0.0.0.0:14550"
    assert endpoint_with_bind("tcpin:5760", "127.0.0.1") == "tcpin:127.0.0.1:5760"
    assert endpoint_with_bind("udpout:127.0.0.1:14550", "0.0.0.0") == "udpout:127.0.0.1:14550"


# --- a mission script (missions/scripts/fly_plan.py, real MAVSDK) against our vehicle

SCRIPT = Path(__file__).resolve().parents[2] / "missions" / "scripts" / "fly_plan.py"
SHORT = (
    waypoint(1500.0, 0.0, 300.0),
    waypoint(1500.0, 1500.0, 300.0),
    MissionItem(Command.NAV_RETURN_TO_LAUNCH),
)
# Simulated time runs this many times the wall clock while MAVSDK talks to the
# vehicle: its timeouts are wall time, the vehicle's are simulated time.
SCRIPT_SPEED = "4"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.skipif(
    importlib.util.find_spec("mavsdk") is None
    or importlib.util.find_spec("bridge.vehicle.vehicle") is None,
    reason="needs the mavsdk package and bridge.vehicle.vehicle",
)
def test_the_mavsdk_mission_script_flies_a_plan_against_our_vehicle(tmp_path):
    plan = write_plan(tmp_path / "short.plan", SHORT)
    port = _free_udp_port()  # MAVSDK listens here, the vehicle sends to it
    summary = tmp_path / "served.json"
    simulator = subprocess.Popen(
        [
            *SITL, "fly", "--air-start", "--lat", repr(HOME.lat_deg), "--lon", repr(HOME.lon_deg),
            "--field-elevation", repr(HOME.alt_msl_m), "--heading", "0", "--speed", SCRIPT_SPEED,
            "--gcs", "none", "--sdk", f"udpout:127.0.0.1:{port}", "--summary", str(summary),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        _wait_for_line(simulator, "sitl: flying ground stations")
        script = subprocess.run(
            [sys.executable, str(SCRIPT), str(plan), "--connect", f"udpin://127.0.0.1:{port}"],
            capture_output=True,
            text=True,
            timeout=PROCESS_TIMEOUT_S,
        )
        simulator.send_signal(signal.SIGINT)
        out, err = simulator.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        simulator.kill()
        simulator.wait()
    assert script.returncode == 0, script.stdout + script.stderr[-3000:]
    lines = script.stdout
    assert "uploaded 3 items" in lines and "mission started" in lines
    assert "item 2 of 3 current" in lines and "home:" in lines
    assert simulator.returncode == 0, out + err
    s = json.loads(summary.read_text())
    assert s["outcome"] == "served"
    flown = f"{lines}\n{[(e['time_s'], e['message']) for e in s['events']]}"
    assert s["items_total"] == 2, flown  # the uploaded mission
    # where the loiter had taken the aircraft when the upload came (wall-clock timing)
    # decides whether a waypoint is reached or passed (flown over its finish line)
    done = [(e["seq"], e["kind"]) for e in s["events"] if e["kind"] in ("reached", "passed")]
    assert [seq for seq, _ in done] == [0, 1], flown
    modes = [e["message"] for e in s["events"] if e["kind"] == "mode"]
    assert any("-> AUTO" in m for m in modes) and any("-> RTL" in m for m in modes)
