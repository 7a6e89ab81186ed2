"""``sitl fly --autopilot px4 --px4 BUILD_DIR --mission FILE`` with a FAKE PX4.

A real PX4 is not built on CI machines: the launcher is flown against
tests/support/fake_px4.py in a build folder of its own (``bin/px4``, ``etc/``). The
fake takes the parameters, the mission and PX4's sequence, then claims every item
reached while the aircraft never leaves the runway: our closest-approach check must
catch it (exit 5), and its whole process group must be gone afterwards.
"""

import json
import os
import random
import subprocess
import sys
from pathlib import Path

from launch_helpers import HOME, gone, plan

from bridge.px4.mission_link import px4_mode, read_params

SUPPORT = Path(__file__).parents[1] / "support"
ROOT = Path(__file__).parents[2]
PROCESS_TIMEOUT_S = 180.0  # (a guard against a hang, not a speed test)


def fake_build(tmp_path: Path) -> Path:
    build = tmp_path / "build"
    (build / "bin").mkdir(parents=True)
    (build / "etc").mkdir()
    px4 = build / "bin" / "px4"
    px4.write_text(f'#!/bin/sh\nexec {sys.executable} {SUPPORT / "fake_px4.py"} "$@"\n')
    px4.chmod(0o755)
    return build


def test_px4_takes_its_parameters_mission_and_sequence_then_is_stopped(tmp_path) -> None:
    report_path, summary = tmp_path / "fake.json", tmp_path / "summary.json"
    instance = random.randrange(100, 900)  # (TCP 4560 + N and UDP 14540 + N out of the way)
    done = subprocess.run(
        [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "px4",
         "--px4", str(fake_build(tmp_path)), "--instance", str(instance), "--speed", "max",
         "--mission", str(plan(tmp_path)), "--summary", str(summary)],
        capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S, cwd=ROOT,
        env=dict(os.environ, FAKE_PX4_REPORT=str(report_path)),
    )  # fmt: skip
    assert done.returncode == 5, done.stdout + done.stderr
    report = json.loads(report_path.read_text())
    assert report["autostart"] == "1030"
    argv = report["argv"]
    assert argv[:3] == ["-d", "-i", str(instance)] and argv[3] == "-w"
    assert argv[-1] == str(tmp_path / "build" / "etc")
    wanted = read_params(ROOT / "missions/px4/c172.params")
    assert set(report["params"]) == {name for name, _, _ in wanted}  # every one, over MAVLink
    assert report["params"]["FW_AIRSPD_TRIM"] == 47.0
    assert [m[0] for m in report["mission"]] == [0, 1, 2]  # PX4: no home item
    assert report["mission"][0][1] == 22
    manual, takeoff, mission = px4_mode(1), px4_mode(4, 2), px4_mode(4, 4)
    modes = report["modes"]
    assert modes.index(manual) < modes.index(takeoff) < modes.index(mission)
    data = json.loads(summary.read_text())
    assert data["outcome"] == "incomplete"
    assert data["items_missing"] == [1, 2]
    assert data["settings"]["autopilot"] == "px4"
    assert (HOME.lat_deg, HOME.lon_deg) == (35.0844, -106.6504)
    for pid in (report["pid"], report["child"]):
        assert gone(pid)


def test_a_build_folder_without_px4_is_refused(tmp_path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "px4", "--px4", str(tmp_path)],
        capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S, cwd=ROOT,
    )  # fmt: skip
    assert done.returncode == 2
    assert "not a PX4 SITL build folder" in done.stderr
