"""The vehicle as QGroundControl (APM plugin) sees it: a pymavlink client replays QGC's
connect sequence against a real MavlinkVehicle on loopback (ephemeral ports).

AUTOPILOT_VERSION request, PARAM_REQUEST_LIST (every parameter, right count),
mission download, a plan upload with home at seq 0, SET_MODE and DO_SET_MODE, and
arming in AUTO starting the mission (a runway take-off from KAEG). Also the
telemetry rates (in simulated time) and their changes by SET_MESSAGE_INTERVAL and
REQUEST_DATA_STREAM, and the command latency.
"""

import math
import time

import pytest
from vehicle_harness import HOME, Gcs, VehicleHarness

from bridge.vehicle.telemetry import S
from bridge.vehicle.vehicle import DEFAULT_RATES_HZ
from sitl.autopilot.param_table import ParamTable
from sitl.autopilot.params import params_for

M = S  # pymavlink dialect constants
TAKEOFF_ALT_M = 60.0


def home_item(gcs: Gcs, seq: int = 0):
    """QGC-APM's seq 0: home, NAV_WAYPOINT in MAV_FRAME_GLOBAL (alt MSL)."""
    return gcs.mav.mission_item_int_encode(
        1,
        1,
        seq,
        M.MAV_FRAME_GLOBAL,
        M.MAV_CMD_NAV_WAYPOINT,
        0,
        1,
        0,
        0,
        0,
        0,
        round(HOME.lat_deg * 1e7),
        round(HOME.lon_deg * 1e7),
        HOME.alt_msl_m,
    )


def plan_items(gcs: Gcs) -> list:
    """Home, NAV_TAKEOFF, two waypoints 2 km out along the runway (frame 3, QGC's)."""
    items = [home_item(gcs)]
    items.append(
        gcs.mav.mission_item_int_encode(
            1,
            1,
            1,
            M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            M.MAV_CMD_NAV_TAKEOFF,
            0,
            1,
            10,
            0,
            0,
            math.nan,
            0,
            0,
            TAKEOFF_ALT_M,
        )
    )
    for seq, (dn, de) in ((2, (1500.0, 1300.0)), (3, (3000.0, 0.0))):
        lat, lon = HOME.to_geodetic(dn, de)
        items.append(
            gcs.mav.mission_item_int_encode(
                1,
                1,
                seq,
                M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                M.MAV_CMD_NAV_WAYPOINT,
                0,
                1,
                0,
                0,
                0,
                math.nan,
                round(lat * 1e7),
                round(lon * 1e7),
                150.0,
            )
        )
    return items


def upload(gcs: Gcs, items: list, use_int_answer: bool = True) -> object:
    """The upload exchange (answer each request with its item); the final MISSION_ACK."""
    gcs.mav.mission_count_send(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
    while True:
        reply = gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout_s=5.0)
        if reply.get_type() == "MISSION_ACK":
            return reply
        assert reply.target_system == 255 and reply.target_component == 190
        gcs.mav.send(items[reply.seq])


def download(gcs: Gcs) -> list:
    """MISSION_REQUEST_LIST -> every item by MISSION_REQUEST_INT -> MISSION_ACK."""
    gcs.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
    count = gcs.wait("MISSION_COUNT", timeout_s=5.0).count
    items = []
    for seq in range(count):
        gcs.mav.mission_request_int_send(1, 1, seq, M.MAV_MISSION_TYPE_MISSION)
        items.append(gcs.wait("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s, timeout_s=5.0))
    gcs.mav.mission_ack_send(1, 1, M.MAV_MISSION_ACCEPTED, M.MAV_MISSION_TYPE_MISSION)
    return items


@pytest.fixture
def runway():
    with VehicleHarness(runway=True, speed=4.0) as harness:
        gcs = Gcs(harness.port)
        yield harness, gcs
        gcs.close()


def test_qgc_connect_sequence_then_arming_in_auto_starts_the_mission(runway):
    harness, gcs = runway
    beat = gcs.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1)
    assert (beat.type, beat.autopilot) == (M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert beat.custom_mode == 0 and not beat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # MANUAL
    assert gcs.master.mavlink20()  # the vehicle speaks MAVLink 2

    # AUTOPILOT_VERSION, as QGC asks for it (REQUEST_MESSAGE 148) and the old way (520)
    sent = time.perf_counter()
    ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    latency_s = time.perf_counter() - sent
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    version = gcs.wait("AUTOPILOT_VERSION")
    for bit in ("MISSION_INT", "COMMAND_INT", "MAVLINK2", "PARAM_ENCODE_C_CAST"):
        assert version.capabilities & getattr(M, f"MAV_PROTOCOL_CAPABILITY_{bit}"), bit
    assert version.flight_sw_version >> 24 == 4  # ArduPlane 4.x
    assert gcs.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES).result == M.MAV_RESULT_ACCEPTED
    gcs.wait("AUTOPILOT_VERSION")
    print(f"command latency (REQUEST_MESSAGE -> ACK, 4x real time): {latency_s * 1000:.1f} ms")

    # every parameter, once, with the right count and index
    gcs.mav.param_request_list_send(1, 1)
    values: dict[int, object] = {}
    deadline = time.monotonic() + 10.0
    count = None
    while (count is None or len(values) < count) and time.monotonic() < deadline:
        message = gcs.recv(0.2)
        if message is not None and message.get_type() == "PARAM_VALUE":
            count = message.param_count
            values[message.param_index] = message
            assert message.param_type == M.MAV_PARAM_TYPE_REAL32
    table = ParamTable(params_for("c172"))
    assert count == len(table) and sorted(values) == list(range(count))
    by_name = {v.param_id: v.param_value for v in values.values()}
    assert by_name["WP_RADIUS"] == pytest.approx(100.0)
    assert by_name["TRIM_ARSPD_CM"] == pytest.approx(5000.0)
    assert by_name["LIM_ROLL_CD"] == pytest.approx(4000.0, abs=0.01)
    assert by_name["SIM_GPS_DISABLE"] == 0.0

    # mission download of the empty mission, then the plan upload with home at seq 0
    assert download(gcs) == []
    ack = upload(gcs, plan_items(gcs))
    assert ack.type == M.MAV_MISSION_ACCEPTED and ack.mission_type == M.MAV_MISSION_TYPE_MISSION
    assert len(harness.loop.autopilot.mission_items) == 3  # home is not flown
    current = gcs.wait("MISSION_CURRENT", lambda m: m.total == 3)
    assert current.mission_state == M.MISSION_STATE_NOT_STARTED
    back = download(gcs)
    assert [m.command for m in back] == [16, 22, 16, 16]
    assert back[0].frame == M.MAV_FRAME_GLOBAL
    assert back[0].x == round(HOME.lat_deg * 1e7) and back[0].z == pytest.approx(HOME.alt_msl_m)
    assert back[1].z == pytest.approx(TAKEOFF_ALT_M)

    # SET_MODE (legacy) to FBWA and DO_SET_MODE to AUTO: the next heartbeat says so
    gcs.mav.set_mode_send(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5)
    assert gcs.wait("COMMAND_ACK", lambda m: m.command == 11).result == M.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1 and m.custom_mode == 5, 1.3)
    ack = gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 10)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", lambda m: m.get_srcComponent() == 1 and m.custom_mode == 10, 1.3)

    # arming in AUTO starts the mission: the take-off (seq 1) becomes current and active
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    armed = gcs.wait(
        "HEARTBEAT",
        lambda m: m.get_srcComponent() == 1 and m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED,
        1.3,
    )
    assert armed.custom_mode == 10
    gcs.wait(
        "MISSION_CURRENT", lambda m: m.seq == 1 and m.mission_state == M.MISSION_STATE_ACTIVE, 5.0
    )
    rolling = gcs.wait("VFR_HUD", lambda m: m.groundspeed > 5.0, timeout_s=20.0)
    assert rolling.throttle > 50
    texts = [m.text for m in gcs.seen if m.get_type() == "STATUSTEXT"]
    assert any("AUTO" in t for t in texts), texts  # the mode change was told


def test_telemetry_rates_and_their_changes():
    # at real time: a rate is per simulated second and at most per wall second
    # (bridge.vehicle.streams), so at 4x the rates per simulated second are a quarter
    with VehicleHarness(speed=1.0) as harness:
        gcs = Gcs(harness.port)
        seen = gcs.collect("ATTITUDE", 0.5)  # (let the defaults settle)
        rates = measure_rates(gcs, 4.0)
        for msg_id, hz in DEFAULT_RATES_HZ.items():
            name = M.mavlink_map[msg_id].msgname
            if hz >= 1.0:
                assert rates.get(name, 0.0) == pytest.approx(hz, rel=0.15), (name, rates)
        heartbeat_hz = rates["HEARTBEAT"]
        assert heartbeat_hz == pytest.approx(1.0, rel=0.15)
        print("telemetry rates [Hz, simulated time]:", {k: round(v, 2) for k, v in rates.items()})

        # SET_MESSAGE_INTERVAL: ATTITUDE at 50 Hz, BATTERY_STATUS off; GET gives it back
        assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 20000).result == 0
        assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 147, -1).result == 0
        assert gcs.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 30).result == 0
        assert gcs.wait("MESSAGE_INTERVAL", lambda m: m.message_id == 30).interval_us == 20000
        # REQUEST_DATA_STREAM: POSITION at 2 Hz
        gcs.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_POSITION, 2, 1)
        gcs.collect("ATTITUDE", 0.3)
        rates = measure_rates(gcs, 3.0)
        assert rates["ATTITUDE"] == pytest.approx(50.0, rel=0.15)
        assert rates["GLOBAL_POSITION_INT"] == pytest.approx(2.0, rel=0.2)
        assert "BATTERY_STATUS" not in rates
        # an unknown message id is refused, interval 0 restores the default
        assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000).result == 3
        assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 0).result == 0
        gcs.close()
        assert seen


def measure_rates(gcs: Gcs, wall_s: float) -> dict[str, float]:
    """Per message type: the rate [Hz of simulated time] over ``wall_s`` of collecting."""
    times: dict[str, list[float]] = {}
    start = len(gcs.seen)
    gcs.collect("none", wall_s)
    boot = None
    for message in gcs.seen[start:]:
        if message.get_srcComponent() != 1:
            continue
        t = getattr(message, "time_boot_ms", None)
        if t is not None:
            boot = t / 1000.0
        if boot is not None:
            times.setdefault(message.get_type(), []).append(boot)
    span = max(t[-1] for t in times.values()) - min(t[0] for t in times.values())
    return {name: len(t) / span for name, t in times.items() if len(t) >= 2}
