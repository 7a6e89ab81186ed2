"""Bad input to the vehicle: each refused with the matching answer, nothing lost.

Missions with an invalid item (latitude out of range, NaN, an unsupported frame or
command, more items than the limit, a fence) are refused with their MAV_MISSION_*
result and the mission flown before stays; an out-of-range PARAM_SET keeps the
value; an unknown command gets UNSUPPORTED; malformed frames are counted and
dropped and the link goes on; MAVFTP is refused; disarming in the air needs force.
"""

import math
import os
import random

import pytest
from vehicle_harness import HOME, Gcs, VehicleHarness

os.environ.setdefault("MAVLINK20", "1")

from bridge.vehicle.mission_protocol import MAX_MISSION_ITEMS
from bridge.vehicle.telemetry import S as M
from sitl.autopilot.mission.executor import MissionItem

GOOD = [MissionItem.waypoint(*HOME.to_geodetic(2000.0, 0.0), 300.0)] * 2


@pytest.fixture(scope="module")
def vehicle():
    with VehicleHarness(speed=4.0, mission=GOOD) as harness:
        gcs = Gcs(harness.port)
        gcs.wait("HEARTBEAT")
        yield harness, gcs
        gcs.close()


def item(
    gcs: Gcs, seq: int, *, frame=6, command=16, lat=35.15, lon=-106.79, alt=300.0, as_int=True
):
    if as_int:
        return gcs.mav.mission_item_int_encode(
            1, 1, seq, frame, command, 0, 1, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), alt
        )
    return gcs.mav.mission_item_encode(1, 1, seq, frame, command, 0, 1, 0, 0, 0, 0, lat, lon, alt)


def upload(gcs: Gcs, items: list, mission_type: int = 0):
    gcs.mav.mission_count_send(1, 1, len(items), mission_type)
    while True:
        reply = gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout_s=5.0)
        if reply.get_type() == "MISSION_ACK":
            return reply
        gcs.mav.send(items[reply.seq])


def mission_unchanged(harness: VehicleHarness, gcs: Gcs) -> None:
    assert list(harness.loop.autopilot.mission_items) == GOOD
    gcs.mav.mission_request_list_send(1, 1, 0)
    assert gcs.wait("MISSION_COUNT").count == len(GOOD) + 1  # home at seq 0
    gcs.wait("MISSION_CURRENT", lambda m: m.total == len(GOOD))


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("latitude", M.MAV_MISSION_INVALID_PARAM5_X),
        ("longitude", M.MAV_MISSION_INVALID_PARAM6_Y),
        ("nan_latitude", M.MAV_MISSION_INVALID_PARAM5_X),
        ("nan_altitude", M.MAV_MISSION_INVALID_PARAM7),
        ("frame", M.MAV_MISSION_UNSUPPORTED_FRAME),
        ("command", M.MAV_MISSION_UNSUPPORTED),
        ("jump", M.MAV_MISSION_INVALID_PARAM1),
    ],
)
def test_an_invalid_item_is_refused_and_the_mission_stays(vehicle, case, expected):
    harness, gcs = vehicle
    good = item(gcs, 1)
    bad = {
        "latitude": lambda: item(gcs, 2, lat=91.0),
        "longitude": lambda: item(gcs, 2, lon=-181.0),
        "nan_latitude": lambda: item(gcs, 2, lat=math.nan, as_int=False, frame=3),
        "nan_altitude": lambda: item(gcs, 2, alt=math.nan),
        "frame": lambda: item(gcs, 2, frame=M.MAV_FRAME_LOCAL_NED),
        "command": lambda: item(gcs, 2, command=M.MAV_CMD_DO_SET_SERVO, frame=2),
        "jump": lambda: gcs.mav.mission_item_int_encode(
            1, 1, 2, 2, M.MAV_CMD_DO_JUMP, 0, 1, 7, 1, 0, 0, 0, 0, 0
        ),
    }[case]()
    home = item(gcs, 0, frame=M.MAV_FRAME_GLOBAL, lat=HOME.lat_deg, lon=HOME.lon_deg, alt=1779.0)
    mark = gcs.mark()
    ack = upload(gcs, [home, good, bad, item(gcs, 3)])
    assert ack.type == expected and ack.mission_type == 0
    text = gcs.wait("STATUSTEXT", lambda m: "refused" in m.text, since=mark)
    assert "item 2" in text.text
    mission_unchanged(harness, gcs)


def test_more_items_than_the_limit_and_fences_are_refused(vehicle):
    harness, gcs = vehicle
    mark = gcs.mark()
    gcs.mav.mission_count_send(1, 1, MAX_MISSION_ITEMS + 1, 0)
    ack = gcs.wait("MISSION_ACK")
    assert ack.type == M.MAV_MISSION_NO_SPACE
    text = gcs.wait("STATUSTEXT", lambda m: "more than" in m.text, since=mark).text
    assert str(MAX_MISSION_ITEMS + 1) in text
    # a geofence upload: not supported; its download is empty; the mission is untouched
    fence = gcs.mav.mission_item_int_encode(
        1,
        1,
        0,
        0,
        M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        0,
        1,
        1000,
        0,
        0,
        0,
        351452000,
        -1067953000,
        0,
        M.MAV_MISSION_TYPE_FENCE,
    )
    ack = upload(gcs, [fence], mission_type=M.MAV_MISSION_TYPE_FENCE)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_UNSUPPORTED, M.MAV_MISSION_TYPE_FENCE)
    gcs.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_FENCE)
    assert gcs.wait("MISSION_COUNT", lambda m: m.mission_type == 1).count == 0
    mission_unchanged(harness, gcs)


def test_plain_mission_request_clients_are_answered_in_kind(vehicle):
    harness, gcs = vehicle
    home = item(gcs, 0, frame=0, lat=HOME.lat_deg, lon=HOME.lon_deg, alt=1779.0, as_int=False)
    items = [home] + [item(gcs, s, frame=3, as_int=False) for s in (1, 2)]
    gcs.mav.mission_count_send(1, 1, len(items), 0)
    kinds = []
    while True:
        reply = gcs.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
        if reply.get_type() == "MISSION_ACK":
            break
        kinds.append(reply.get_type())
        gcs.mav.send(items[reply.seq])
    assert reply.type == M.MAV_MISSION_ACCEPTED
    assert kinds[1:] == ["MISSION_REQUEST", "MISSION_REQUEST"]  # after the first MISSION_ITEM
    gcs.mav.mission_request_send(1, 1, 1, 0)
    back = gcs.wait("MISSION_ITEM", lambda m: m.seq == 1)
    assert back.x == pytest.approx(35.15, abs=1e-5) and back.frame == 3  # float32
    # put the good mission back for the other tests
    home_int = item(gcs, 0, frame=0, lat=HOME.lat_deg, lon=HOME.lon_deg, alt=1779.0)
    good = [item(gcs, s + 1, lat=i.lat_deg, lon=i.lon_deg, alt=i.alt_m) for s, i in enumerate(GOOD)]
    assert upload(gcs, [home_int, *good]).type == M.MAV_MISSION_ACCEPTED
    assert [round(i.lat_deg, 6) for i in harness.loop.autopilot.mission_items] == [
        round(i.lat_deg, 6) for i in GOOD
    ]
    harness.loop.autopilot.set_mission(GOOD, harness.loop.time_s)  # (bit-for-bit GOOD)


def test_param_set_out_of_range_keeps_the_value_and_a_good_one_applies(vehicle):
    harness, gcs = vehicle
    mark = gcs.mark()
    gcs.mav.param_set_send(1, 1, b"WP_RADIUS", -5.0, M.MAV_PARAM_TYPE_REAL32)
    kept = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WP_RADIUS")
    assert kept.param_value == pytest.approx(100.0)
    refusal = gcs.wait("STATUSTEXT", lambda m: "Param refused" in m.text, since=mark)
    assert "WP_RADIUS" in refusal.text
    gcs.mav.param_set_send(1, 1, b"WP_RADIUS", math.nan, M.MAV_PARAM_TYPE_REAL32)
    assert gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WP_RADIUS").param_value == 100.0
    assert harness.loop.autopilot.params.acceptance_radius_m == 100.0
    # a refusal by the autopilot's own checks (min airspeed above the cruise speed)
    gcs.mav.param_set_send(1, 1, b"ARSPD_FBW_MIN", 60.0, M.MAV_PARAM_TYPE_REAL32)
    assert gcs.wait("PARAM_VALUE", lambda m: m.param_id == "ARSPD_FBW_MIN").param_value == 35.0
    # a good one, read back by name and by index
    gcs.mav.param_set_send(1, 1, b"WP_RADIUS", 150.0, M.MAV_PARAM_TYPE_REAL32)
    set_value = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "WP_RADIUS" and m.param_value > 100)
    assert set_value.param_value == 150.0
    assert harness.loop.autopilot.params.acceptance_radius_m == 150.0
    gcs.mav.param_request_read_send(1, 1, b"", set_value.param_index)
    assert (
        gcs.wait("PARAM_VALUE", lambda m: m.param_index == set_value.param_index).param_value == 150
    )
    # failure injection by parameter: the world gets the fault and says so
    mark = gcs.mark()
    gcs.mav.param_set_send(1, 1, b"SIM_ENGINE_FAIL", 1.0, M.MAV_PARAM_TYPE_REAL32)
    gcs.wait("STATUSTEXT", lambda m: "fault engine injected" in m.text, since=mark)
    status = gcs.wait("SYS_STATUS")
    assert not status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    gcs.mav.param_set_send(1, 1, b"SIM_ENGINE_FAIL", 0.0, M.MAV_PARAM_TYPE_REAL32)
    gcs.wait("STATUSTEXT", lambda m: "engine-restore" in m.text, since=mark)
    gcs.mav.param_set_send(1, 1, b"SIM_WIND_SPD", 8.0, M.MAV_PARAM_TYPE_REAL32)
    gcs.wait("STATUSTEXT", lambda m: "fault wind injected" in m.text, since=mark)
    # an unknown name: no value, a text
    gcs.mav.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)
    text = gcs.wait("STATUSTEXT", lambda m: "unknown" in m.text, since=mark).text
    assert "NO_SUCH_PARAM" in text


def test_unknown_command_bad_mode_and_commands_for_others(vehicle):
    harness, gcs = vehicle
    assert gcs.command(31000).result == M.MAV_RESULT_UNSUPPORTED
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, 99).result == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 12345).result == M.MAV_RESULT_UNSUPPORTED
    # NaN is MAVSDK's "unset": never a crash, and read as unset where it can be
    nan = math.nan
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, nan, nan, nan).result == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, nan).result == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_GET_HOME_POSITION, nan, nan).result == M.MAV_RESULT_ACCEPTED
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, nan).result == M.MAV_RESULT_DENIED
    assert gcs.command(M.MAV_CMD_DO_CHANGE_SPEED, nan, nan).result == M.MAV_RESULT_ACCEPTED
    assert harness.vehicle.stats.errors == 0
    before = harness.vehicle.stats.not_for_us
    gcs.mav.command_long_send(7, 1, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0, 0)
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 148).result == 0  # (the link goes on)
    assert harness.vehicle.stats.not_for_us == before + 1
    assert not [m for m in gcs.seen if m.get_type() == "COMMAND_ACK" and m.command == 20]


def test_disarming_in_the_air_needs_force(vehicle):
    harness, gcs = vehicle
    mark = gcs.mark()
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == M.MAV_RESULT_FAILED
    assert harness.loop.autopilot.armed
    gcs.wait("STATUSTEXT", lambda m: "Disarm" in m.text, since=mark)
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == 0
    assert not harness.loop.autopilot.armed
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 2989).result == 0  # MAVProxy's force
    assert harness.loop.autopilot.armed


def test_malformed_frames_are_counted_and_dropped_and_ping_and_ftp_answered(vehicle):
    harness, gcs = vehicle
    before = harness.vehicle.stats
    before_malformed = sum(e.malformed for e in harness.vehicle.endpoints)
    frame = bytearray(gcs.mav.ping_encode(1, 7, 0, 0).pack(gcs.mav))
    frame[-1] ^= 0xFF  # a bad checksum
    gcs.master.write(bytes(frame))
    gcs.master.write(b"\xfd\x09\x00\x00")  # a truncated frame
    gcs.master.write(bytes(range(40, 80)))  # junk
    gcs.mav.ping_send(123456, 42, 0, 0)
    pong = gcs.wait("PING", lambda m: m.seq == 42)
    assert (pong.time_usec, pong.target_system, pong.target_component) == (123456, 255, 190)
    assert sum(e.malformed for e in harness.vehicle.endpoints) >= before_malformed + 2
    assert not [m for m in gcs.seen if m.get_type() == "PING" and m.seq == 7]
    # MAVFTP: an OpenFileRO is refused with a NAK (FileNotFound), so clients fall back
    payload = bytes([5, 0, 0, 4, 10, 0, 0, 0, 0, 0, 0, 0]) + b"@PARAM/param.pck"
    gcs.mav.file_transfer_protocol_send(0, 1, 1, list(payload.ljust(251, b"\0")))
    nak = gcs.wait("FILE_TRANSFER_PROTOCOL")
    data = bytes(nak.payload)
    assert (data[0], data[3], data[4], data[5], data[12]) == (6, 129, 1, 4, 10)
    assert before.received > 0


FUZZED = (
    "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT",
    "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_REQUEST_LIST", "MISSION_SET_CURRENT",
    "MISSION_CLEAR_ALL", "PARAM_SET", "PARAM_REQUEST_READ", "REQUEST_DATA_STREAM", "PING",
    "TIMESYNC", "MANUAL_CONTROL", "SET_POSITION_TARGET_GLOBAL_INT", "FILE_TRANSFER_PROTOCOL",
)  # fmt: skip


KNOWN_COMMANDS = (
    11,
    16,
    17,
    20,
    21,
    22,
    176,
    178,
    179,
    189,
    192,
    224,
    300,
    400,
    410,
    510,
    511,
    512,
    520,
)


def fuzz_value(base: str, length: int, rng: random.Random) -> object:
    """An extreme value of a MAVLink field type (``length`` > 0: an array of them)."""
    if length:
        if base == "char":
            return bytes(rng.randrange(256) for _ in range(length))
        return [fuzz_value(base, 0, rng) for _ in range(length)]
    if base in ("float", "double"):
        return rng.choice([0.0, -1.0, 1.0, 1e9, -1e9, math.nan, math.inf, 21196.0, 2989.0])
    bits = {"int8_t": 8, "uint8_t": 8, "int16_t": 16, "uint16_t": 16, "int32_t": 32,
            "uint32_t": 32, "int64_t": 64, "uint64_t": 64, "char": 8}[base]  # fmt: skip
    if base.startswith("u") or base == "char":
        return rng.choice([0, 1, 2, 255 % (1 << bits), (1 << bits) - 1])
    return rng.choice([0, 1, -1, -(1 << (bits - 1)), (1 << (bits - 1)) - 1])


def test_fuzzed_messages_never_break_the_vehicle(vehicle):
    harness, gcs = vehicle
    rng = random.Random(6)
    mav = gcs.mav
    for _ in range(400):
        name = rng.choice(FUZZED)
        cls = M.mavlink_map[getattr(M, f"MAVLINK_MSG_ID_{name}")]
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        fields = {
            name: fuzz_value(kind, lengths[name], rng)
            for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True)
        }
        if "command" in fields and rng.random() < 0.8:  # mostly commands the vehicle knows
            fields["command"] = rng.choice(KNOWN_COMMANDS)
        for target in ("target_system", "target", "target_component"):
            if target in fields and rng.random() < 0.8:
                fields[target] = 1 if target != "target_component" else rng.choice([0, 1])
        mav.send(cls(**fields))
    # the fuzz may have asked for floods of telemetry (huge message rates) that fill the
    # client's UDP buffer and lose datagrams: ping as a client does, again until answered
    # (answered even if the fuzz crashed the aircraft)
    for seq in range(77, 87):
        gcs.mav.ping_send(7, seq, 0, 0)
        try:
            gcs.wait("PING", lambda m, seq=seq: m.seq == seq, timeout_s=2.0)
            break
        except AssertionError:
            continue
    else:
        raise AssertionError("the vehicle answered none of 10 PINGs after the fuzz")
    assert harness.error is None and harness.vehicle.stats.errors == 0
    print("fuzz: vehicle stats", harness.vehicle.stats.line(), "flight:", harness.loop.error)
