"""CI mission replays: the golden missions of tests/golden_missions/*.toml.

Each TOML names a mission file (relative to itself), the aircraft, the seed, the
wind and turbulence and the simulated duration, and under ``[expect]`` the
outcome, the mission items reached (in order) and upper bounds on the figures of
the flight summary (SI: cross_track_max_m, cross_track_rms_m, alt_error_max_m,
alt_error_rms_m, airspeed_error_max_mps). Each is flown at max speed with the
built-in autopilot in-process (bridge.run.builtin.run, on its sensor estimator).

With ``separate_process = true`` it is flown again with the autopilot as a
separate process over the HIL link: ``sitl fly --autopilot px4 --air-start``
(the simulator: trimmed 300 m above the mission's home, heading for the first
waypoint) and ``sitl autopilot --connect`` (the built-in autopilot as PX4),
for ``separate_duration_s`` of simulated time; the same items must be reached
within the same bounds, or those of ``[expect_separate]`` where it gives one.
"""

import io
import json
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest

from bridge.run.builtin import BuiltinRequest, load_plan, mission_heading_deg, run
from bridge.run.summary import FlightReport
from sitl.environment.wind import SteadyWind, parse_wind
from sitl.profile.aircraft import load_aircraft

GOLDEN_DIR = Path(__file__).parents[1] / "golden_missions"
GOLDEN = sorted(GOLDEN_DIR.glob("*.toml"))
BOUNDS = (
    "cross_track_max_m",
    "cross_track_rms_m",
    "alt_error_max_m",
    "alt_error_rms_m",
    "airspeed_error_max_mps",
)
KNOWN_KEYS = {
    "mission",
    "aircraft",
    "seed",
    "wind",
    "turbulence",
    "duration_s",
    "expect",
    "separate_process",
    "separate_duration_s",
    "expect_separate",
}
SITL = [sys.executable, "-m", "bridge.cli"]
# A guard against a hang of the separate processes [s of wall time], not a speed test.
PROCESS_TIMEOUT_S = 300.0
# Lockstep: the simulator waits this long [s] for each answer, so that a busy machine
# slows the flight instead of flying stale controls (what a 10 ms timeout would do).
LOCKSTEP_TIMEOUT_S = 5.0


def load_golden(path: Path) -> dict[str, Any]:
    """The golden mission's TOML, checked for unknown keys."""
    data = tomllib.loads(path.read_text())
    unknown = set(data) - KNOWN_KEYS
    assert not unknown, f"{path.name}: unknown keys {sorted(unknown)}"
    for table in ("expect", "expect_separate"):
        unknown = set(data.get(table, {})) - {"outcome", "items_reached", *BOUNDS}
        assert not unknown, f"{path.name}: unknown [{table}] keys {sorted(unknown)}"
    return data


def fly_golden(path: Path) -> FlightReport:
    """Fly one golden mission in-process at max speed; the report."""
    golden = load_golden(path)
    request = BuiltinRequest(
        aircraft=load_aircraft(golden["aircraft"]),
        mission=load_plan(str(path.parent / golden["mission"])),
        speed=math.inf,
        duration_s=golden["duration_s"],
        seed=golden["seed"],
        wind=parse_wind(golden["wind"]) if "wind" in golden else SteadyWind(),
        turbulence=golden.get("turbulence"),
        progress=False,
    )
    return run(request, out=io.StringIO())


def check_figures(name: str, figures: dict[str, Any], expect: dict[str, Any]) -> None:
    """Every bound of ``expect`` holds for ``figures`` (a measured None fails)."""
    for key in BOUNDS:
        if key in expect:
            value = figures[key]
            assert value is not None and value <= expect[key], (
                f"{name}: {key} = {value} above its bound {expect[key]}"
            )


@pytest.mark.parametrize("path", GOLDEN, ids=[p.stem for p in GOLDEN])
def test_golden_mission_in_process(path: Path) -> None:
    expect = load_golden(path)["expect"]
    report = fly_golden(path)
    assert report.outcome == expect["outcome"], report.reason
    assert list(report.items_reached) == expect["items_reached"]
    check_figures(path.stem, report.to_json(), expect)


SEPARATE = [p for p in GOLDEN if load_golden(p).get("separate_process")]


@pytest.mark.process
@pytest.mark.parametrize("path", SEPARATE, ids=[p.stem for p in SEPARATE])
def test_golden_mission_with_the_autopilot_in_a_separate_process(
    path: Path, tmp_path: Path
) -> None:
    golden = load_golden(path)
    expect = {**golden["expect"], **golden.get("expect_separate", {})}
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
    check_figures(path.stem, flown, expect)
