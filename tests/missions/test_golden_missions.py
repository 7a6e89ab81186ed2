"""CI mission replays: the golden missions of tests/golden_missions/*.toml, through ``sitl batch``.

Each TOML is a suite of one case (the format of missions/README.md, bridge.batch.suite):
``[defaults]`` name the mission file (relative to the suite), the aircraft, the seed,
the wind and turbulence and the simulated duration; ``[expect]`` the outcome, the
mission items reached (in order) and upper bounds on the summary's figures. The whole
folder is flown as one batch on the product's local pool (bridge.batch.engine, two
workers), and each suite's case must pass.

With ``[extra] separate_process = true`` it is flown again with the autopilot as a
separate process over the HIL link: ``sitl fly --autopilot px4 --air-start``
(the simulator: trimmed 300 m above the mission's home, heading for the first
waypoint) and ``sitl autopilot --connect`` (the built-in autopilot as PX4),
for ``separate_duration_s`` of simulated time; the same items must be reached
within the same bounds, or those of ``[extra.expect_separate]`` where it gives one.
"""

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from bridge.batch.engine import BatchOptions, run_batch
from bridge.batch.expect import failures
from bridge.batch.suite import Suite, load_suite
from bridge.run.builtin import load_plan, mission_heading_deg

GOLDEN_DIR = Path(__file__).parents[1] / "golden_missions"
GOLDEN = sorted(GOLDEN_DIR.glob("*.toml"))
SITL = [sys.executable, "-m", "bridge.cli"]
# A guard against a hang of the separate processes [s of wall time], not a speed test.
PROCESS_TIMEOUT_S = 300.0
# Lockstep: the simulator waits this long [s] for each answer, so that a busy machine
# slows the flight instead of flying stale controls (what a 10 ms timeout would do).
LOCKSTEP_TIMEOUT_S = 5.0
WORKERS = 2  # the machine's cores (CI's too)


def load_golden(path: Path) -> Suite:
    """The golden mission's suite (one case), checked as ``sitl batch`` checks it."""
    suite = load_suite(path)
    assert len(suite.cases) == 1, f"{path.name}: a golden mission is a suite of one case"
    return suite


@pytest.fixture(scope="module")
def golden_results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    """Every golden suite flown as one batch on the local pool: result lines by suite."""
    cases = [case for path in GOLDEN for case in load_golden(path).cases]
    out = tmp_path_factory.mktemp("golden")
    outcome = run_batch(cases, BatchOptions(out_dir=str(out), workers=WORKERS, plots=False))
    assert (out / "junit.xml").is_file()
    return {line["suite"]: line for line in outcome.results}


@pytest.mark.parametrize("path", GOLDEN, ids=[p.stem for p in GOLDEN])
def test_golden_mission_in_process(path: Path, golden_results: dict[str, dict[str, Any]]) -> None:
    suite = load_golden(path)
    line = golden_results[suite.name]
    assert line["status"] == "passed", line["error"] or line["failures"]
    assert (
        line["summary"]["items_reached"][: len(suite.cases[0].expect["items_reached"])]
        == (suite.cases[0].expect["items_reached"])
    )


SEPARATE = [p for p in GOLDEN if load_golden(p).extra.get("separate_process")]


@pytest.mark.process
@pytest.mark.parametrize("path", SEPARATE, ids=[p.stem for p in SEPARATE])
def test_golden_mission_with_the_autopilot_in_a_separate_process(
    path: Path, tmp_path: Path
) -> None:
    suite = load_golden(path)
    case = suite.cases[0]
    golden = {**case.settings, **suite.extra}
    expect = {**case.expect, **suite.extra.get("expect_separate", {})}
    plan = load_plan(str(path.parent / golden["mission"]))
    home = plan.home
    heading = mission_heading_deg(plan.items, home) or 0.0
    simulator = subprocess.Popen(
        [
            *SITL, "fly", "--autopilot", "px4", "--port", "0", "--air-start",
            "--aircraft", golden["aircraft"], "--seed", str(golden["seed"]),
            "--lat", repr(home.lat_deg), "--lon", repr(home.lon_deg),
            "--field-elevation", repr(home.alt_msl_m), "--heading", repr(heading),
            "--speed", "max", "--duration", str(golden["separate_duration_s"]),
            "--lockstep-timeout", str(LOCKSTEP_TIMEOUT_S),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )  # fmt: skip
    summary = tmp_path / "autopilot.json"
    try:
        assert simulator.stdout is not None
        first = simulator.stdout.readline()
        port = re.search(r"listening for PX4 on [\d.]+:(\d+)", first)
        assert port, first
        pilot = subprocess.run(
            [
                *SITL, "autopilot", "--connect", f"tcp:127.0.0.1:{port.group(1)}",
                "--aircraft", golden["aircraft"], "--mission", str(path.parent / golden["mission"]),
                "--summary", str(summary),
            ],
            capture_output=True,
            text=True,
            timeout=PROCESS_TIMEOUT_S,
        )  # fmt: skip
        out, _ = simulator.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        simulator.kill()
        simulator.wait()
    assert simulator.returncode == 0, first + out
    assert pilot.returncode == 0, pilot.stdout + pilot.stderr
    flown = json.loads(summary.read_text())["summary"]
    assert flown["reached"][: len(expect["items_reached"])] == expect["items_reached"]
    bounds = {k: v for k, v in expect.items() if k not in ("outcome", "items_reached")}
    bounds = {k: v for k, v in bounds.items() if k in flown}  # (no landing in the air start)
    assert not failures(bounds, flown), failures(bounds, flown)
