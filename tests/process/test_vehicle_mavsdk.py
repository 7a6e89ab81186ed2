"""MAVSDK (pip ``mavsdk`` 4.x, its asyncio API) flies a mission on our vehicle.

Two real processes on loopback: ``sitl fly --autopilot builtin`` (the c172 at rest
on the runway at Double Eagle II, KAEG, heading 40, disarmed in MANUAL, as ArduPlane
boots) sending to an ephemeral port as it sends to 14540, and
tests/support/clients/mavsdk_mission.py listening there. The client connects, waits for the
vehicle's health (global position, home, armable), a position and the home, uploads
a take-off item (MAVSDK's vehicle action TAKEOFF) and four waypoints 600 m apart
along the runway heading, downloads them back, arms, starts the mission (MAVSDK
switches to AUTO: a runway take-off), follows its progress to the end, holds,
returns to launch, and reads and sets WP_LOITER_RAD (an out-of-range value refused,
the value kept).

--speed 8: MAVSDK's 0.5 s command and mission timeouts are wall time, and the
vehicle answers within a tick (0.01 s simulated) however fast it runs; its
heartbeats come every 1/8 s of wall time, well inside MAVSDK's 3 s link timeout even
when a busy machine holds the simulation to 1x. About 130 s simulated.
"""

import json
import math
import re
import sys
from pathlib import Path

import pytest
from clients.line_process import LineProcess
from clients.vehicle_process import START_TIMEOUT_S, SitlVehicle, free_udp_port

from bridge.run.builtin import HOME_ELEVATION_M, HOME_HEADING_DEG, HOME_LAT_DEG, HOME_LON_DEG
from sitl.geodesy import LocalFrame

pytest.importorskip("mavsdk.asyncio", reason="pip install mavsdk (the test extra)")

CLIENT = Path(__file__).parents[1] / "support" / "clients" / "mavsdk_mission.py"
HOME = LocalFrame(HOME_LAT_DEG, HOME_LON_DEG, HOME_ELEVATION_M)
SPEED = "8"  # x real time (module docstring)
TAKEOFF_ALONG_M = 1000.0  # the take-off item's position: the runway course from home
TAKEOFF_ALT_M = 60.0
ALT_M = 80.0  # the waypoints' altitude above home
# Waypoints (along the runway heading, to its right) [m]: the take-off (a roll of
# about 700 m, then the climb) ends some 1600 m along, before the first one.
LEGS_M = ((2200.0, 0.0), (2800.0, 120.0), (3400.0, -120.0), (4000.0, 0.0))
N_ITEMS = 1 + len(LEGS_M)
PARAM = "WP_LOITER_RAD"
PARAM_DEFAULT_M = 500.0  # sitl.autopilot.params: c172 loiter_radius_m
PARAM_NEW_M = 350.0
PARAM_OUT_OF_RANGE_M = 5.0  # below WP_LOITER_RAD's 10 m minimum (param_table)
CLIENT_TIMEOUT_S = 240.0  # guard against a hang, not a speed test
STEP_TIMEOUT_S = 30.0
MISSION_TIMEOUT_S = 150.0
EXIT_TIMEOUT_S = 15.0
DEG_TOL = 1.0e-6  # degE7 rounding and float32 on the way back [deg]
RUNWAY_ALT_TOL_M = 5.0  # the estimate's height on the runway (baro and GPS noise)


def along_runway(along_m: float, right_m: float, alt_m: float) -> list[float]:
    """[lat, lon, alt above home] ``along_m`` from home on the runway heading."""
    heading = math.radians(HOME_HEADING_DEG)
    north = along_m * math.cos(heading) - right_m * math.sin(heading)
    east = along_m * math.sin(heading) + right_m * math.cos(heading)
    lat, lon = HOME.to_geodetic(north, east)
    return [round(lat, 7), round(lon, 7), alt_m]


def takeoff() -> list[float]:
    """The take-off item's [lat, lon, alt above home]."""
    return along_runway(TAKEOFF_ALONG_M, 0.0, TAKEOFF_ALT_M)


def waypoints() -> list[list[float]]:
    """[lat, lon, alt above home] of LEGS_M."""
    return [along_runway(along, right, ALT_M) for along, right in LEGS_M]


def parse(output: str) -> tuple[dict[str, list[dict]], dict | None, dict | None]:
    """The client's STEP lines by name, its DONE and FAILED records."""
    steps: dict[str, list[dict]] = {}
    done = failed = None
    for line in output.splitlines():
        kind, _, text = line.partition(" ")
        if kind == "STEP":
            record = json.loads(text)
            steps.setdefault(record["name"], []).append(record)
        elif kind == "DONE":
            done = json.loads(text)
        elif kind == "FAILED":
            failed = json.loads(text)
    return steps, done, failed


@pytest.fixture(scope="module")
def flight() -> dict:
    """Run the vehicle and the MAVSDK client once; their records."""
    port = free_udp_port()
    plan = waypoints()
    # the client first: its start-up (imports, MAVSDK) overlaps the vehicle's
    client = LineProcess(
        [
            sys.executable,
            str(CLIENT),
            "--port",
            str(port),
            "--waypoints",
            json.dumps(plan),
            "--takeoff",
            json.dumps(takeoff()),
            "--param",
            PARAM,
            "--param-value",
            str(PARAM_NEW_M),
            "--param-bad",
            str(PARAM_OUT_OF_RANGE_M),
            "--timeout",
            str(STEP_TIMEOUT_S),
            "--mission-timeout",
            str(MISSION_TIMEOUT_S),
            "--connect-timeout",
            str(START_TIMEOUT_S + STEP_TIMEOUT_S),
        ],
        name="mavsdk client",
    )
    try:
        with SitlVehicle(
            ["--speed", SPEED, "--seed", "0", "--gcs", "none", "--sdk", f"udpout:127.0.0.1:{port}"],
            air_start=False,
        ) as vehicle:
            client.wait_for(r"^(DONE|FAILED) ", CLIENT_TIMEOUT_S)
            status = vehicle.stop()
        client_status = client.finish(EXIT_TIMEOUT_S)
    finally:
        client.stop()
    output = client.output()
    steps, done, failed = parse(output)
    report = f"client:\n{output}\nvehicle:\n{vehicle.output()}"
    assert failed is None and client_status == 0 and done is not None, report
    t0 = steps["connect"][-1]["t"]  # wall times from the connection on [s]
    print(f"vehicle ready: {vehicle.ready_s:7.2f} s after its start")
    print("\n".join(f"{name:>13}: {r[-1]['t'] - t0:7.2f} s" for name, r in steps.items()))
    return {
        "steps": steps,
        "done": done,
        "client": output,
        "plan": [takeoff(), *plan],
        "vehicle": vehicle.output(),
        "status": status,
        "report": report,
    }


def step(flight: dict, name: str) -> dict:
    return flight["steps"][name][-1]


def test_connects_to_an_ardupilot_fixed_wing(flight):
    connect = step(flight, "connect")
    assert connect["system_id"] == 1
    assert connect["autopilot"] == "ARDUPILOT"
    assert connect["vehicle"] == "FIXED_WING"


def test_position_and_home(flight):
    health = step(flight, "health")
    assert health["global_position_ok"] and health["home_position_ok"] and health["armable"]
    position = step(flight, "position")
    home = step(flight, "home")
    assert home["lat"] == pytest.approx(HOME.lat_deg, abs=DEG_TOL)
    assert home["lon"] == pytest.approx(HOME.lon_deg, abs=DEG_TOL)
    assert home["alt"] == pytest.approx(HOME.alt_msl_m, abs=0.01)
    north, east = HOME.to_ne(position["lat"], position["lon"])
    assert math.hypot(north, east) < 5.0  # at rest at the start of its roll
    assert position["rel_alt"] == pytest.approx(0.0, abs=RUNWAY_ALT_TOL_M)
    assert position["in_air"] is False  # EXTENDED_SYS_STATE: on the ground
    assert position["flight_mode"] == "MANUAL"


def test_mission_uploads_and_downloads_unchanged(flight):
    assert step(flight, "upload")["items"] == N_ITEMS
    back = step(flight, "download")["items"]
    assert len(back) == len(flight["plan"])
    for (lat, lon, alt), (lat0, lon0, alt0) in zip(back, flight["plan"], strict=True):
        assert lat == pytest.approx(lat0, abs=DEG_TOL)
        assert lon == pytest.approx(lon0, abs=DEG_TOL)
        assert alt == pytest.approx(alt0, abs=0.01)


def test_arms_starts_and_follows_to_the_end(flight):
    arm = step(flight, "arm")
    assert (arm["armed_before"], arm["armed"]) == (False, True)
    assert step(flight, "start")["flight_mode"] == "MISSION"
    progress = step(flight, "finished")["progress"]
    currents = [current for current, _ in progress]
    assert all(total == N_ITEMS for _, total in progress)
    assert currents == sorted(currents)  # never backwards
    assert set(range(1, N_ITEMS + 1)) <= set(currents)  # every item on the way, the end
    assert step(flight, "finished")["finished"] is True
    assert step(flight, "finished")["in_air"] is True
    # the vehicle's own account: the runway take-off, every waypoint, the end
    vehicle = flight["vehicle"]
    assert "mode MANUAL -> AUTO (commanded)" in vehicle
    assert "runway take-off (NAV_TAKEOFF)" in vehicle, flight["report"]
    assert "liftoff" in vehicle
    for index in range(1, N_ITEMS):
        assert re.search(rf"waypoint {index} (reached|passed)", vehicle), flight["report"]
    assert "mission complete" in vehicle


def test_hold_then_return_to_launch(flight):
    assert step(flight, "hold")["flight_mode"] == "HOLD"
    rtl = step(flight, "rtl")
    assert rtl["flight_mode"] == "RETURN_TO_LAUNCH"
    assert rtl["now_from_home_m"] < rtl["from_home_m"] - 250.0
    assert "-> LOITER (commanded)" in flight["vehicle"]
    assert "LOITER -> RTL (commanded)" in flight["vehicle"], flight["report"]


def test_reads_and_sets_a_parameter(flight):
    param = step(flight, "param")
    assert param["before"] == pytest.approx(PARAM_DEFAULT_M)
    assert param["after"] == pytest.approx(PARAM_NEW_M)
    assert param["refused"], "the out-of-range value was accepted"
    assert param["kept"] == pytest.approx(PARAM_NEW_M)


def test_vehicle_stops_cleanly(flight):
    assert flight["status"] == 0, flight["report"]
    assert "served" in flight["vehicle"]


def test_mavsdk_complains_of_nothing_but_the_refused_value(flight):
    complaints = [line for line in flight["client"].splitlines() if line.startswith("MAVSDK ")]
    assert complaints  # the refused set is retried, then given up
    assert all(PARAM in line for line in complaints), complaints
