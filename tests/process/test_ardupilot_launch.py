"""``sitl fly --autopilot ardupilot --ardupilot BIN [--mission FILE]`` with a FAKE ArduPlane.

A real ArduPlane is not built on CI machines (README: ArduPilot): the launcher is
flown against tests/support/fake_arduplane.py, which takes ArduPlane's command line
and speaks both of its links. The fake claims every item reached while the aircraft
never leaves the runway: our own closest-approach check must catch it (exit 5). Every
way out stops the fake's whole process group (it starts a child of its own).
"""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from launch_helpers import HOME, gone, plan

SUPPORT = Path(__file__).parents[1] / "support"
ROOT = Path(__file__).parents[2]
PROCESS_TIMEOUT_S = 180.0  # (a guard against a hang, not a speed test)


def fake_binary(tmp_path: Path) -> Path:
    path = tmp_path / "arduplane"
    path.write_text(f'#!/bin/sh\nexec {sys.executable} {SUPPORT / "fake_arduplane.py"} "$@"\n')
    path.chmod(0o755)
    return path


def start(tmp_path: Path, *args: str) -> tuple[subprocess.Popen[str], Path]:
    report = tmp_path / "fake.json"
    env = dict(os.environ, FAKE_ARDUPLANE_REPORT=str(report))
    instance = random.randrange(1000, 4000)  # (its MAVLink port, 5760 + 10 N, out of the way)
    cmd = [
        sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "ardupilot",
        "--ardupilot", str(fake_binary(tmp_path)), "--port", "0", "--instance", str(instance),
        *args,
    ]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT
    )
    return proc, report


def test_a_mission_claimed_but_not_flown_is_incomplete_and_the_group_stopped(tmp_path) -> None:
    summary = tmp_path / "summary.json"
    proc, report_path = start(tmp_path, "--mission", str(plan(tmp_path)), "--summary", str(summary))
    out, err = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    assert proc.returncode == 5, out + err
    report = json.loads(report_path.read_text())
    argv = report["argv"]
    assert argv[argv.index("--defaults") + 1] == str(ROOT / "missions/ardupilot/c172.parm")
    home = [float(v) for v in argv[argv.index("-O") + 1].split(",")]
    assert home[:3] == [HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m]
    assert home[3] == pytest.approx(0.0, abs=0.5)  # heading to the take-off point, due north
    assert "-w" in argv and argv[argv.index("--serial0") + 1] == "tcp:0"
    mission = report["mission"]
    assert [m[0] for m in mission] == [0, 1, 2, 3]  # seq 0 is home in ArduPilot's missions
    assert mission[0][2:] == [round(HOME.lat_deg * 1e7), round(HOME.lon_deg * 1e7), HOME.alt_msl_m]
    assert [m[1] for m in mission[1:]] == [22, 16, 16]
    data = json.loads(summary.read_text())
    assert data["outcome"] == "incomplete"
    assert data["items_missing"] == [1, 2]  # the waypoints: never approached
    assert data["items_reached"] == [0]  # the take-off: ArduPilot's word only
    assert "not within 200 m" in data["reason"]
    assert data["settings"]["autopilot"] == "ardupilot"
    assert "sitl fly: incomplete (exit 5)" in out
    assert "ArduPilot: Reached waypoint #1" in out
    for pid in (report["pid"], report["child"]):
        assert gone(pid), f"process {pid} of the autopilot's group still runs"


def test_a_signal_stops_the_flight_and_the_whole_group(tmp_path) -> None:
    proc, report_path = start(tmp_path, "--mission", str(plan(tmp_path)))
    assert proc.stdout is not None
    deadline = time.monotonic() + PROCESS_TIMEOUT_S
    for line in proc.stdout:  # until the fake has the mission
        if "started ArduPlane" in line or time.monotonic() > deadline:
            break
    while not (report_path.exists() and json.loads(report_path.read_text())["mission"]):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    assert proc.returncode in (130, 5), out + err  # interrupted (or ended just before)
    assert "Traceback" not in err
    report = json.loads(report_path.read_text())
    for pid in (report["pid"], report["child"]):
        assert gone(pid)


def test_without_a_mission_it_serves_until_the_duration(tmp_path) -> None:
    proc, report_path = start(tmp_path, "--duration", "3")
    out, err = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    assert proc.returncode == 0, out + err
    assert "duration reached at t = 3.000 s" in out
    assert "ArduPlane's MAVLink: tcp:127.0.0.1:" in out
    report = json.loads(report_path.read_text())
    assert gone(report["pid"]) and gone(report["child"])


def test_a_binary_that_is_not_there_is_refused(tmp_path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "ardupilot",
         "--ardupilot", str(tmp_path / "none")],
        capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S, cwd=ROOT,
    )  # fmt: skip
    assert done.returncode == 2
    assert "not an executable file" in done.stderr
