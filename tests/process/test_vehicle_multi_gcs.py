"""Several ground stations at once, on every kind of endpoint: all see the vehicle,
all command it, each gets its own answers. Also MAVSDK's way of uploading (a real
waypoint at seq 0, frame 6) flown to MISSION_ITEM_REACHED in the uploader's numbering.
"""

import os
import time

import pytest
from vehicle_harness import HOME, Gcs, VehicleHarness

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from bridge.vehicle.telemetry import S as M
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode


def vehicle_beat(gcs: Gcs, condition=lambda m: True, timeout_s: float = 3.0):
    return gcs.wait(
        "HEARTBEAT",
        lambda m: m.get_srcSystem() == 1 and m.get_srcComponent() == 1 and condition(m),
        timeout_s,
    )


def test_two_ground_stations_both_see_and_both_command():
    with VehicleHarness(speed=4.0) as harness:
        qgc = Gcs(harness.port, source_system=255, source_component=190)
        proxy = Gcs(harness.port, source_system=254, source_component=230)
        for gcs in (qgc, proxy):
            vehicle_beat(gcs)
            gcs.wait("GLOBAL_POSITION_INT")
        assert len(harness.vehicle.peers) == 2

        # one changes the mode: both see it; only the sender gets the ACK
        sent = time.perf_counter()
        ack = qgc.command(M.MAV_CMD_DO_SET_MODE, 1, Mode.RTL)
        latency_s = time.perf_counter() - sent
        assert ack.result == M.MAV_RESULT_ACCEPTED and ack.target_system == 255
        for gcs in (qgc, proxy):
            vehicle_beat(gcs, lambda m: m.custom_mode == Mode.RTL, 1.3)
        # the other one changes it back, by the RTL-free way (LOITER by DO_SET_MODE)
        ack = proxy.command(M.MAV_CMD_DO_SET_MODE, 1, Mode.LOITER)
        assert (ack.result, ack.target_system, ack.target_component) == (0, 254, 230)
        for gcs in (qgc, proxy):
            vehicle_beat(gcs, lambda m: m.custom_mode == Mode.LOITER, 1.3)
        qgc_acks = [m for m in qgc.seen if m.get_type() == "COMMAND_ACK"]
        assert all(m.target_system == 255 for m in qgc_acks)
        # both stations' heartbeats reach the GCS failsafe's input
        assert harness.loop.autopilot.last_gcs_heartbeat_s is not None
        print(f"DO_SET_MODE -> ACK at 4x real time: {latency_s * 1000:.1f} ms")
        qgc.close()
        proxy.close()


def test_udpout_and_tcpin_endpoints_serve_at_the_same_time():
    listener = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=253)
    port = listener.port.getsockname()[1]
    with VehicleHarness(
        speed=4.0, endpoints=("udpin:127.0.0.1:0", f"udpout:127.0.0.1:{port}", "tcpin:127.0.0.1:0")
    ) as harness:
        # udpout: the vehicle talks first, as PX4 does to 14550/14540
        beat = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0)
        assert beat is not None and beat.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
        tcp_address = harness.vehicle.endpoints[2].local_address
        assert tcp_address is not None
        tcp = mavutil.mavlink_connection(
            f"tcp:127.0.0.1:{tcp_address[1]}", source_system=252, source_component=190
        )
        tcp.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert tcp.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0) is not None
        tcp.mav.command_long_send(1, 1, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0, 0)
        ack = tcp.recv_match(type="COMMAND_ACK", blocking=True, timeout=5.0)
        assert ack is not None and ack.result == 0 and ack.target_system == 252
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            beat = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
            if beat is not None and beat.custom_mode == Mode.RTL:
                break
        else:
            pytest.fail("the udpout station did not see the mode change")
        # the udpout station commands too (it answers from the port the vehicle sends to)
        listener.mav.command_long_send(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 12, 0, 0, 0, 0, 0)
        ack = listener.recv_match(type="COMMAND_ACK", blocking=True, timeout=5.0)
        assert ack is not None and ack.result == 0 and ack.target_system == 253
        tcp.close()
    listener.close()


def test_mavsdk_style_mission_from_seq0_is_flown_in_its_own_numbering():
    """MAVSDK's Mission plugin: seq 0 a real waypoint (frame 6, current 1), then
    MISSION_CURRENT and MISSION_ITEM_REACHED in the same numbering, started by AUTO."""
    with VehicleHarness(speed=10.0) as harness:
        sdk = Gcs(harness.port, source_system=245, source_component=190)
        vehicle_beat(sdk)
        points = [HOME.to_geodetic(900.0, 700.0), HOME.to_geodetic(1800.0, 0.0)]
        items = [
            sdk.mav.mission_item_int_encode(
                1,
                1,
                seq,
                M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                M.MAV_CMD_NAV_WAYPOINT,
                int(seq == 0),
                1,
                0.0,
                1.0,
                0.0,
                float("nan"),
                round(lat * 1e7),
                round(lon * 1e7),
                300.0,
            )
            for seq, (lat, lon) in enumerate(points)
        ]
        sdk.mav.mission_count_send(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
        while True:
            reply = sdk.wait(["MISSION_REQUEST_INT", "MISSION_ACK"], timeout_s=5.0)
            if reply.get_type() == "MISSION_ACK":
                break
            sdk.mav.send(items[reply.seq])
        assert reply.type == M.MAV_MISSION_ACCEPTED
        assert len(harness.loop.autopilot.mission_items) == 2  # seq 0 is flown
        assert sdk.command(M.MAV_CMD_DO_SET_MODE, 1, Mode.AUTO).result == 0
        sdk.wait("MISSION_CURRENT", lambda m: m.seq == 0 and m.total == 2, 3.0)
        reached = sdk.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 1, timeout_s=15.0)
        assert reached.seq == 1
        first = [m.seq for m in sdk.seen if m.get_type() == "MISSION_ITEM_REACHED"]
        assert first[0] == 0  # waypoint 0 reached (or passed) first
        sdk.close()


def test_a_tcp_client_endpoint_connects_out():
    station = mavutil.mavlink_connection("tcpin:127.0.0.1:0", source_system=251)
    port = station.listen.getsockname()[1]
    with VehicleHarness(speed=4.0, endpoints=("udpin:127.0.0.1:0", f"tcp:127.0.0.1:{port}")):
        beat = station.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0)
        assert beat is not None and beat.get_srcSystem() == 1
        station.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 242, 0, 0, 0, 0, 0, 0)
        home = station.recv_match(type="HOME_POSITION", blocking=True, timeout=5.0)
        assert home is not None and home.latitude == round(HOME.lat_deg * 1e7)
    station.close()


@pytest.mark.parametrize("identity", ["px4", "generic"])
def test_other_identities_speak_their_own_modes(identity):
    with VehicleHarness(speed=4.0, identity=identity) as harness:
        gcs = Gcs(harness.port)
        beat = vehicle_beat(gcs)
        if identity == "px4":
            assert beat.autopilot == M.MAV_AUTOPILOT_PX4
            assert beat.custom_mode == (4 << 16) | (3 << 24)  # AUTO.LOITER
        else:
            assert (beat.autopilot, beat.custom_mode) == (M.MAV_AUTOPILOT_GENERIC, Mode.LOITER)
        # MAVSDK's PX4-style DO_SET_MODE (AUTO, RTL) works on both
        assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 5).result == M.MAV_RESULT_ACCEPTED
        assert harness.loop.autopilot.mode is Mode.RTL
        # without home at seq 0: a download of the runner's mission starts at its item 0
        harness.loop.autopilot.set_mission(
            [MissionItem.waypoint(*HOME.to_geodetic(1000.0, 0.0), 300.0)], harness.loop.time_s
        )
        gcs.wait("MISSION_CURRENT", lambda m: m.total == 1, 3.0)
        gcs.mav.mission_request_list_send(1, 1, 0)
        assert gcs.wait("MISSION_COUNT").count == 1
        gcs.mav.mission_request_int_send(1, 1, 0, 0)
        item = gcs.wait("MISSION_ITEM_INT")
        assert (item.frame, item.z) == (M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 300.0)
        gcs.close()
