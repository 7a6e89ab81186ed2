"""The vehicle's commands in flight, each answered and carried out: modes by every
encoding, RTL, take-off altitude, speed, reposition (GUIDED), home, set current,
clear; the heartbeat sent at once after a change; every frame to the recorder's sink.
"""

import math

import pytest
from vehicle_harness import HOME, Gcs, VehicleHarness, distance_m

from bridge.vehicle.telemetry import S as M
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode

MISSION = [
    MissionItem.waypoint(*HOME.to_geodetic(3000.0, 3000.0), 300.0),
    MissionItem.waypoint(*HOME.to_geodetic(6000.0, 0.0), 300.0),
    MissionItem.waypoint(*HOME.to_geodetic(0.0, 0.0), 300.0),
]


@pytest.fixture(scope="module")
def flying():
    frames: list[tuple[bytes, bool]] = []
    with VehicleHarness(speed=4.0, mission=MISSION) as harness:
        harness.vehicle.frame_sink = lambda frame, out: frames.append((frame, out))
        gcs = Gcs(harness.port)
        gcs.wait("HEARTBEAT")
        yield harness, gcs, frames
        gcs.close()


def vehicle_beat(gcs: Gcs, condition, timeout_s: float = 1.3):
    return gcs.wait(
        "HEARTBEAT", lambda m: m.get_srcComponent() == 1 and condition(m), timeout_s=timeout_s
    )


def test_mode_changes_by_every_encoding_and_the_heartbeat_follows_at_once(flying):
    harness, gcs, _ = flying
    sink = harness.vehicle.frame_sink
    sent: list[tuple[float, bytes]] = []  # every frame out, at its simulated time [s]

    def stamped(frame: bytes, out: bool) -> None:
        sink(frame, out)
        if out:
            sent.append((harness.loop.time_s, frame))

    changes = (
        (lambda: gcs.command(M.MAV_CMD_DO_SET_MODE, 1, Mode.AUTO), Mode.AUTO),  # ArduPilot
        (lambda: gcs.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 5), Mode.RTL),  # PX4 (AUTO, RTL)
        (lambda: gcs.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_STABILIZE_ARMED), Mode.FBWA),
        (lambda: gcs.command(M.MAV_CMD_NAV_LOITER_UNLIM), Mode.LOITER),
        (lambda: gcs.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH), Mode.RTL),
        (lambda: gcs.command(M.MAV_CMD_MISSION_START), Mode.AUTO),
    )
    harness.vehicle.frame_sink = stamped
    try:
        for send, mode in changes:
            ack = send()
            assert ack.result == M.MAV_RESULT_ACCEPTED, mode
            vehicle_beat(gcs, lambda m, n=int(mode): m.custom_mode == n)
            assert harness.loop.autopilot.mode is mode
    finally:
        harness.vehicle.frame_sink = sink
    # at once: the heartbeat with the new mode goes out in the tick that sent the ACK
    # (simulated time, so a loaded machine cannot fail it), not at the next 1 Hz beat
    parser = M.MAVLink(None)
    out = [(t, parser.parse_buffer(frame)[0]) for t, frame in sent]
    acks = [(i, t) for i, (t, m) in enumerate(out) if m.get_type() == "COMMAND_ACK"]
    for (i, acked_s), (_, mode) in zip(acks, changes, strict=True):
        beat_s, beat = next((t, m) for t, m in out[i:] if m.get_type() == "HEARTBEAT")
        assert (beat.custom_mode, beat_s) == (mode, acked_s), mode


def test_speed_takeoff_reposition_home_and_set_current(flying):
    harness, gcs, _ = flying
    ap = harness.loop.autopilot
    assert gcs.command(M.MAV_CMD_DO_CHANGE_SPEED, 0, 45.0, -1).result == 0
    assert ap._airspeed_cmd() == 45.0
    assert gcs.command(M.MAV_CMD_DO_CHANGE_SPEED, 0, 500.0, -1).result == M.MAV_RESULT_DENIED
    # set current: wire seq 2 is the autopilot's item 1 (home at seq 0)
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, Mode.AUTO).result == 0
    assert gcs.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 2).result == 0
    gcs.wait("MISSION_CURRENT", lambda m: m.seq == 2 and m.total == 3, 3.0)
    assert ap.current_seq == 1
    gcs.mav.mission_set_current_send(1, 1, 3)
    gcs.wait("MISSION_CURRENT", lambda m: m.seq == 3, 3.0)
    assert gcs.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 9).result == M.MAV_RESULT_DENIED
    # reposition (COMMAND_INT, relative altitude): GUIDED to that point
    lat, lon = HOME.to_geodetic(-2000.0, 1000.0)
    gcs.mav.command_int_send(
        1,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        M.MAV_CMD_DO_REPOSITION,
        0,
        0,
        -1,
        1,
        0,
        math.nan,
        round(lat * 1e7),
        round(lon * 1e7),
        350.0,
    )
    assert gcs.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_REPOSITION).result == 0
    vehicle_beat(gcs, lambda m: m.custom_mode == Mode.GUIDED)
    assert ap.status is not None
    target = ap._mode_target
    assert target is not None and target.alt_rel_m == pytest.approx(350.0)
    # home: DO_SET_HOME at a point (MSL), then HOME_POSITION tells it
    new_home = HOME.to_geodetic(500.0, 0.0)
    assert gcs.command(M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, *new_home, 1800.0).result == 0
    position = gcs.wait("HOME_POSITION", lambda m: abs(m.altitude - 1800000) < 2, 3.0)
    # (COMMAND_LONG carries float32 degrees: 0.4 m here)
    assert distance_m(position.latitude / 1e7, position.longitude / 1e7, *new_home) < 1.0
    assert gcs.command(M.MAV_CMD_GET_HOME_POSITION).result == 0
    # a take-off command sets TAKEOFF with its altitude
    assert gcs.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 400.0).result == 0
    vehicle_beat(gcs, lambda m: m.custom_mode == Mode.TAKEOFF)
    assert ap.takeoff_alt_rel_m == 400.0


def test_land_flies_the_missions_landing(flying):
    harness, gcs, _ = flying
    mark = gcs.mark()
    assert gcs.command(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_DENIED  # no NAV_LAND yet
    gcs.wait("STATUSTEXT", lambda m: "no NAV_LAND" in m.text, since=mark)
    land = MissionItem(21, *HOME.to_geodetic(0.0, 0.0), 0.0)
    harness.loop.autopilot.set_mission([*MISSION, land], harness.loop.time_s)  # (the runner's)
    gcs.wait("MISSION_CURRENT", lambda m: m.total == 4, 3.0)
    assert gcs.command(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_ACCEPTED
    gcs.wait("MISSION_CURRENT", lambda m: m.seq == 4 and m.total == 4, 3.0)  # home at 0
    vehicle_beat(gcs, lambda m: m.custom_mode == Mode.AUTO)


def test_clear_all_and_auto_without_a_mission(flying):
    harness, gcs, _ = flying
    gcs.mav.mission_clear_all_send(1, 1, M.MAV_MISSION_TYPE_ALL)
    assert gcs.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert harness.loop.autopilot.mission_items == ()
    gcs.wait("MISSION_CURRENT", lambda m: m.total == 0 and m.mission_state == 1, 3.0)
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, Mode.AUTO).result == M.MAV_RESULT_DENIED
    gcs.mav.mission_request_list_send(1, 1, 0)
    assert gcs.wait("MISSION_COUNT").count == 0


def test_every_frame_goes_to_the_sink_in_and_out(flying):
    harness, gcs, frames = flying
    gcs.mav.ping_send(99, 5, 0, 0)
    gcs.wait("PING", lambda m: m.seq == 5)
    incoming = [f for f, out in frames if not out]
    outgoing = [f for f, out in frames if out]
    assert incoming and outgoing
    assert all(f[0] == 0xFD for f in outgoing)  # MAVLink 2 frames
    assert harness.vehicle.stats.received >= len(incoming) > 0


def test_gps_failure_by_parameter_shows_in_the_health_bits():
    """On the estimator: SIM_GPS_DISABLE 1 -> no fix, GPS and pre-arm unhealthy; 0 -> back."""
    gps_bit = M.MAV_SYS_STATUS_SENSOR_GPS
    with VehicleHarness(speed=3.0, sensors=True) as harness:
        gcs = Gcs(harness.port)
        ready = gps_bit | M.MAV_SYS_STATUS_PREARM_CHECK  # (once the estimator has settled)
        healthy = gcs.wait(
            "SYS_STATUS", lambda m: m.onboard_control_sensors_health & ready == ready
        )
        assert healthy.onboard_control_sensors_present & M.MAV_SYS_STATUS_GEOFENCE
        gcs.mav.param_set_send(1, 1, b"SIM_GPS_DISABLE", 1.0, M.MAV_PARAM_TYPE_REAL32)
        gcs.wait("GPS_RAW_INT", lambda m: m.fix_type < M.GPS_FIX_TYPE_3D_FIX)
        lost = gcs.wait("SYS_STATUS", lambda m: not m.onboard_control_sensors_health & gps_bit)
        assert not lost.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
        gcs.mav.param_set_send(1, 1, b"SIM_GPS_DISABLE", 0.0, M.MAV_PARAM_TYPE_REAL32)
        gcs.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & gps_bit, 20.0)
        assert harness.loop.estimator is not None
        gcs.close()
