"""MAVProxy (pip MAVProxy 1.8) flies a waypoint file on our vehicle.

Two real processes on loopback: ``sitl fly --autopilot builtin`` (the c172 at rest on
the runway at Double Eagle II, KAEG, heading 40, disarmed in MANUAL, as ArduPlane
boots) sending to an ephemeral port as it sends to 14550, and ``mavproxy.py
--master udpin:127.0.0.1:PORT`` listening there, its stdin a pipe the test types
commands into, in order, each after MAVProxy printed what the one before should
give:

1. connect: ``online system 1``, ``Mode MANUAL``, the parameters received
   (MAVProxy tries MAVFTP first; the vehicle refuses it, it falls back to
   PARAM_REQUEST_LIST);
2. ``wp load FILE``: a QGC WPL 110 file written by sitl.autopilot.mission.files
   (home, NAV_TAKEOFF to 60 m, three waypoints at 80 m along the runway heading,
   NAV_LOITER_UNLIM), ``Sent all 6 waypoints`` and the MISSION_ACK; ``wp list``
   gives the same items back;
3. ``mode AUTO``, ``arm throttle``: arming in AUTO starts the mission, a runway
   take-off; the waypoints reached (the vehicle's STATUSTEXT, ``AP: Reached
   waypoint #N``, and MAVProxy's own ``waypoint N`` from MISSION_CURRENT);
4. ``param show``, ``param set`` and ``param fetch`` (and an out-of-range set,
   refused, the value kept);
5. at the loiter: ``mode RTL``.

Interactive mode on a pipe, not ``--non-interactive``: with that option mavproxy.py
never reads its stdin (its main thread only sleeps), and ``--cmd`` runs every
command at once at the start, before the vehicle could answer the one before.

--speed 8: MAVProxy calls a link down after 5 s of wall time without a packet (its
``timeout`` setting); the vehicle sends many a second of wall time (heartbeats
every 1/8 s; at 1x, when a busy machine holds it there, still every second). About
150 s simulated.
"""

import math
import re
import time

import pytest
from clients.mavproxy_process import MAVPROXY, MAVPROXY_EXIT_STATUS, MavProxy
from clients.vehicle_process import SitlVehicle, free_udp_port

from bridge.run.builtin import HOME_ELEVATION_M, HOME_HEADING_DEG, HOME_LAT_DEG, HOME_LON_DEG
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import save_mission
from sitl.autopilot.mission.mission_file import MissionFile
from sitl.geodesy import LocalFrame

pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="pip install MAVProxy (the test extra)")

HOME = LocalFrame(HOME_LAT_DEG, HOME_LON_DEG, HOME_ELEVATION_M)
SPEED = "8"  # x real time (module docstring)
TAKEOFF_ALT_M = 60.0
TAKEOFF_PITCH_DEG = 10.0
WAYPOINT_ALT_M = 80.0
TAKEOFF_ALONG_M = 1000.0  # the take-off item's position: the runway course from home
# Waypoints along the runway heading and to its right [m]; then the loiter.
# The take-off (a roll of about 700 m, then the climb) ends some 1600 m along: the
# first waypoint is past that, so each item is current for several seconds.
WAYPOINTS_M = ((2200.0, 0.0), (2800.0, 120.0), (3400.0, -120.0))
LOITER_M = (4000.0, 0.0)
N_ITEMS = 2 + len(WAYPOINTS_M) + 1  # home, take-off, waypoints, loiter (wire items)
LOITER_SEQ = N_ITEMS - 1
PARAM = "WP_LOITER_RAD"
PARAM_DEFAULT_M = 500.0  # sitl.autopilot.params: c172 loiter_radius_m
PARAM_NEW_M = 350.0
PARAM_OUT_OF_RANGE_M = 5.0  # below WP_LOITER_RAD's 10 m minimum (param_table)
# Wall-clock guards [s] (against hangs, not speed tests).
CONNECT_TIMEOUT_S = 60.0
STEP_TIMEOUT_S = 20.0
FLIGHT_TIMEOUT_S = 180.0
EXIT_TIMEOUT_S = 15.0
DEG_TOL = 1.0e-6
FETCHED = rf"{PARAM} = (\S+)"  # ``param fetch``'s line
SHOWN = rf"{PARAM}\s+(-?[0-9.]+)$"  # ``param show``'s line (after any prompt)


def along_runway(along_m: float, right_m: float) -> tuple[float, float]:
    """(lat, lon) [deg] ``along_m`` from home on the runway heading, ``right_m`` to its right."""
    heading = math.radians(HOME_HEADING_DEG)
    north = along_m * math.cos(heading) - right_m * math.sin(heading)
    east = along_m * math.sin(heading) + right_m * math.cos(heading)
    lat, lon = HOME.to_geodetic(north, east)
    return round(lat, 7), round(lon, 7)


def mission_items() -> tuple[MissionItem, ...]:
    """Take-off, the waypoints, the loiter (alt above home [m])."""
    items = [
        MissionItem(
            Command.NAV_TAKEOFF,
            *along_runway(TAKEOFF_ALONG_M, 0.0),
            TAKEOFF_ALT_M,
            param1=TAKEOFF_PITCH_DEG,
        )
    ]
    items += [MissionItem.waypoint(*along_runway(*p), WAYPOINT_ALT_M) for p in WAYPOINTS_M]
    items.append(MissionItem(Command.NAV_LOITER_UNLIM, *along_runway(*LOITER_M), WAYPOINT_ALT_M))
    return tuple(items)


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Fly the whole session once; what each side printed, and when."""
    tmp = tmp_path_factory.mktemp("mavproxy")
    wp_file = tmp / "mission.waypoints"
    items = mission_items()
    save_mission(
        wp_file, MissionFile(items=items, home=(HOME.lat_deg, HOME.lon_deg, HOME.alt_msl_m))
    )
    port = free_udp_port()
    times: dict[str, float] = {}
    proxy = MavProxy(port, tmp)  # first: its start-up overlaps the vehicle's
    try:
        with SitlVehicle(
            ["--speed", SPEED, "--seed", "0", "--gcs", f"udpout:127.0.0.1:{port}", "--sdk", "none"],
            air_start=False,
        ) as vehicle:
            t0 = time.monotonic()  # the vehicle flies (its estimator has settled)
            times["vehicle ready"] = t0 - proxy.started_s

            def done(name: str) -> None:
                times[name] = time.monotonic() - t0

            proxy.wait_for(r"online system 1", CONNECT_TIMEOUT_S)
            proxy.wait_for(r"Mode MANUAL", STEP_TIMEOUT_S)
            proxy.wait_for(r"Received \d+ parameters", CONNECT_TIMEOUT_S)
            done("connect + params")
            proxy.command(f"wp load {wp_file}", rf"Sent all {N_ITEMS} waypoints")
            proxy.wait_for(r"MISSION_ACK: TYPE_MISSION: ACCEPTED", STEP_TIMEOUT_S)
            done("wp load")
            mark = proxy.mark()
            proxy.command("wp list", rf"Saved {N_ITEMS} waypoints")
            listed = proxy.lines[mark:]
            done("wp list")
            proxy.command("mode AUTO", r"Mode AUTO")
            done("mode AUTO")
            proxy.command("arm throttle", r"\bARMED$")
            done("arm throttle")
            shown = proxy.command(f"param show {PARAM}", SHOWN)
            proxy.send(f"param set {PARAM} {PARAM_NEW_M:g}")
            # MAVProxy sends a PARAM_SET from its idle loop (and again until the
            # vehicle's PARAM_VALUE has the value): fetch until the new value comes back
            deadline = time.monotonic() + STEP_TIMEOUT_S
            fetched = proxy.command(f"param fetch {PARAM}", FETCHED)
            while float(fetched.group(1)) != PARAM_NEW_M and time.monotonic() < deadline:
                fetched = proxy.command(f"param fetch {PARAM}", FETCHED)
            changed = proxy.command(f"param show {PARAM}", SHOWN)
            refused = proxy.command(
                f"param set {PARAM} {PARAM_OUT_OF_RANGE_M:g}", rf"Failed to set {PARAM}.*"
            )
            kept = proxy.command(f"param show {PARAM}", SHOWN)
            done("params")
            proxy.wait_for(rf"(?:^|> )waypoint {LOITER_SEQ}$", FLIGHT_TIMEOUT_S)
            done("at the loiter")
            proxy.command("mode RTL", r"Mode RTL")
            done("mode RTL")
            vehicle.wait_for(r"-> RTL \(commanded\)", STEP_TIMEOUT_S)
            vehicle_status = vehicle.stop()
    finally:
        proxy_status = proxy.quit()
    report = f"mavproxy:\n{proxy.output()}\nvehicle:\n{vehicle.output()}"
    (tmp / "report.txt").write_text(report)
    print("\n".join(f"{name:>16}: {t:7.2f} s" for name, t in times.items()))
    print(f"both outputs: {tmp / 'report.txt'}")
    return {
        "items": items,
        "listed": listed,
        "mavproxy": proxy.output(),
        "vehicle": vehicle.output(),
        "param": [
            shown.group(1),
            fetched.group(1),
            changed.group(1),
            refused.group(0),
            kept.group(1),
        ],
        "proxy_status": proxy_status,
        "vehicle_status": vehicle_status,
        "report": report,
    }


def test_connects_and_reads_the_parameters(flight):
    assert "Detected vehicle 1:1" in flight["mavproxy"]
    count = int(re.search(r"Received (\d+) parameters", flight["mavproxy"]).group(1))
    assert count > 50  # every gain and limit of sitl.autopilot.param_table


def test_wp_load_then_wp_list_gives_the_file_back(flight):
    rows = [line.split() for line in flight["listed"] if re.match(r"^\d+ \d+ -?\d", line)]
    assert len(rows) == N_ITEMS, flight["listed"]
    home, *items = rows
    assert float(home[2]) == pytest.approx(HOME.lat_deg, abs=DEG_TOL)
    assert float(home[3]) == pytest.approx(HOME.lon_deg, abs=DEG_TOL)
    for row, item in zip(items, flight["items"], strict=True):
        assert int(row[0]) == item.command
        assert int(row[1]) == 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT, as in the file
        assert float(row[2]) == pytest.approx(item.lat_deg, abs=DEG_TOL)
        assert float(row[3]) == pytest.approx(item.lon_deg, abs=DEG_TOL)
        assert float(row[4]) == pytest.approx(item.alt_m, abs=0.01)


def test_auto_and_arm_take_off_and_reach_every_waypoint(flight):
    out = flight["mavproxy"]
    assert "AP: mode MANUAL -> AUTO (commanded)" in out
    assert "Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED" in out
    assert "AP: armed" in out
    assert "AP: liftoff" in out, flight["report"]
    # take-off (seq 1) and the three waypoints, in order, by STATUSTEXT
    reached = [int(n) for n in re.findall(r"AP: Reached waypoint #(\d+)", out)]
    assert reached == list(range(1, LOITER_SEQ)), flight["report"]
    # MAVProxy's own account from MISSION_CURRENT
    currents = [int(n) for n in re.findall(r"(?:^|> )waypoint (\d+)$", out, re.MULTILINE)]
    assert currents == list(range(1, LOITER_SEQ + 1))


def test_rtl_at_the_loiter(flight):
    out = flight["mavproxy"]
    assert "AP: mode AUTO -> RTL (commanded)" in out
    assert out.rfind("Mode RTL") > out.rfind(f"waypoint {LOITER_SEQ}")


def test_param_show_set_and_refused(flight):
    shown, fetched, changed, refused, kept = flight["param"]
    assert float(shown) == pytest.approx(PARAM_DEFAULT_M)
    assert float(fetched) == pytest.approx(PARAM_NEW_M)
    assert float(changed) == pytest.approx(PARAM_NEW_M)
    assert f"to {PARAM_OUT_OF_RANGE_M:g}" in refused
    assert float(kept) == pytest.approx(PARAM_NEW_M)
    assert f"AP: Param refused: {PARAM}" in flight["mavproxy"]


def test_no_fence_breach_and_clean_exits(flight):
    assert "fence breach" not in flight["mavproxy"].lower()
    # MAVProxy ends its own way at the end of its stdin: modules unloaded, then
    # sys.exit(1) (mavproxy.py's last line, whatever the reason); not killed
    assert flight["proxy_status"] == MAVPROXY_EXIT_STATUS, flight["report"]
    assert "Unloading module link" in flight["mavproxy"]
    assert flight["vehicle_status"] == 0, flight["report"]


def test_mavproxy_complains_of_nothing(flight):
    out = flight["mavproxy"]
    for complaint in ("timed out", "Request for bad", "Traceback", "Exception", "DENIED", "FAILED"):
        assert complaint not in out, flight["report"]
