"""The vehicle's pure parts: parameter names and scales, URLs, mode encodings, item checks."""

import math
import re

import pytest

from bridge.mavlink.endpoints import KINDS, LISTENING_KINDS, EndpointUrl
from bridge.mavlink.url import LinkUrl, LinkUrlError, UrlProblem, parse_link_url
from bridge.vehicle.mission_items import (
    MissionRefusedError,
    WireItem,
    check_item,
    from_mission_item,
    to_mission_item,
)
from bridge.vehicle.modes import (
    IDENTITIES,
    custom_mode,
    decode_mode,
    decode_set_mode_message,
    identity_named,
)
from bridge.vehicle.telemetry import S as M
from bridge.vehicle.telemetry import landed_state, statustext
from bridge.vehicle.vehicle import MavlinkVehicle
from sitl.autopilot.control.landing import LandPhase
from sitl.autopilot.control.takeoff import TakeoffPhase
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.modes import Mode
from sitl.autopilot.param_table import MAX_NAME_LENGTH, ParamTable
from sitl.autopilot.params import C172_PARAMS
from sitl.geodesy import LocalFrame

ARDUPILOT = IDENTITIES["ardupilot"]
PX4 = IDENTITIES["px4"]
GENERIC = IDENTITIES["generic"]
HOME = LocalFrame(35.0, -106.0, 1779.0)


def test_parameters_carry_arduplane_names_and_units():
    table = ParamTable(C172_PARAMS, wind=(3.0, 270.0))
    assert table.value("LIM_ROLL_CD") == pytest.approx(4000.0)
    assert table.value("TRIM_ARSPD_CM") == pytest.approx(5000.0)
    assert table.value("THR_MAX") == pytest.approx(100.0)
    assert table.value("TRIM_THROTTLE") == pytest.approx(77.0)
    assert table.value("NAVL1_PERIOD") == 17.0
    assert table.value("WP_LOITER_RAD") == 500.0
    assert table.value("ALT_HOLD_RTL") == -1.0  # hold the current altitude
    assert (table.value("SIM_WIND_SPD"), table.value("SIM_WIND_DIR")) == (3.0, 270.0)
    assert all(len(name) <= MAX_NAME_LENGTH for name, _ in table.items())
    # every gain and limit is a parameter: a new AutopilotParams field needs its entry
    assert table.unmapped_fields == (), "map them in sitl/autopilot/param_table.py"
    assert [table.index(name) for name, _ in table.items()] == list(range(len(table)))


def test_parameter_sets_convert_and_refuse():
    table = ParamTable(C172_PARAMS)
    result = table.set("LIM_ROLL_CD", 3000.0)
    assert result.params is not None and result.params.max_bank_rad == pytest.approx(
        math.radians(30.0)
    )
    assert table.set("ALT_HOLD_RTL", 15000.0).params.rtl_alt_rel_m == pytest.approx(150.0)
    assert table.set("ALT_HOLD_RTL", -1.0).params.rtl_alt_rel_m is None
    for name, value, words in (
        ("WP_RADIUS", -5.0, "outside"),
        ("WP_RADIUS", math.nan, "finite"),
        ("FS_GCS_ENABL", 0.5, "whole"),
        ("ARSPD_FBW_MIN", 60.0, "min < cruise"),
    ):
        before = table.params
        with pytest.raises(ValueError, match=words):
            table.set(name, value)
        assert table.params is before
    with pytest.raises(KeyError, match="NOPE"):
        table.set("NOPE", 1.0)


def test_sim_parameters_give_world_faults():
    table = ParamTable(C172_PARAMS)
    assert [f.name for f in table.set("SIM_GPS_DISABLE", 1.0).faults] == ["gps-loss"]
    assert table.set("SIM_GPS_DISABLE", 1.0).faults == ()  # no change: no fault
    assert [f.name for f in table.set("SIM_GPS_DISABLE", 0.0).faults] == ["gps-restore"]
    assert [f.name for f in table.set("SIM_ENGINE_FAIL", 1.0).faults] == ["engine"]
    assert table.set("SIM_WIND_SPD", 10.0).wind == (10.0, 0.0)
    assert table.set("SIM_WIND_DIR", 90.0).wind == (10.0, 90.0)


def test_urls():
    assert EndpointUrl.parse("udpout:127.0.0.1:14550") == EndpointUrl("udpout", "127.0.0.1", 14550)
    assert EndpointUrl.parse("udp:0.0.0.0:14550").kind == "udpin"  # pymavlink's meaning
    for bad, words in (
        ("serial:/dev/tty:57600", "SCHEME"),
        ("udpin:127.0.0.1:70000", "port"),
        ("udpout:127.0.0.1:0", "needs the port"),
        ("tcpin::5760", "no host"),
        ("udpin127.0.0.1", "SCHEME"),
    ):
        with pytest.raises(ValueError, match=words):
            EndpointUrl.parse(bad)
    with pytest.raises(ValueError, match="ardupilot"):
        identity_named("apm")


def test_every_mode_encoding():
    auto = int(Mode.AUTO)
    assert decode_mode(ARDUPILOT, 1, auto) is Mode.AUTO  # ArduPilot DO_SET_MODE
    assert decode_mode(ARDUPILOT, 1 | 128, Mode.RTL) is Mode.RTL  # (armed flag in p1)
    assert decode_mode(GENERIC, 1, 4, 4) is Mode.AUTO  # PX4 style to a non-PX4 identity
    assert decode_mode(GENERIC, 1, 4, 5) is Mode.RTL
    assert decode_mode(PX4, 1, 4, 3) is Mode.LOITER
    assert decode_mode(PX4, 1, 7) is Mode.STABILIZE
    assert decode_mode(ARDUPILOT, M.MAV_MODE_MANUAL_ARMED, 0) is Mode.MANUAL  # base mode only
    assert decode_mode(ARDUPILOT, M.MAV_MODE_STABILIZE_ARMED, 0) is Mode.FBWA
    assert decode_mode(ARDUPILOT, M.MAV_MODE_AUTO_ARMED, 0) is Mode.AUTO
    assert decode_mode(ARDUPILOT, 1, 99) is None
    assert decode_set_mode_message(ARDUPILOT, 1, 12) is Mode.LOITER  # legacy SET_MODE
    assert decode_set_mode_message(PX4, 1, custom_mode(PX4, Mode.RTL)) is Mode.RTL
    for mode in Mode:  # PX4's heartbeat encoding reads back (GUIDED shows as a hold)
        expected = Mode.LOITER if mode is Mode.GUIDED else mode
        assert decode_set_mode_message(PX4, 1, custom_mode(PX4, mode)) is expected
        assert custom_mode(ARDUPILOT, mode) == int(mode)


def wire(**changes: float) -> WireItem:
    fields = dict(
        seq=1,
        frame=6,
        command=16,
        current=0,
        autocontinue=1,
        param1=0.0,
        param2=0.0,
        param3=0.0,
        param4=math.nan,
        x=35.1,
        y=-106.8,
        z=300.0,
    )
    fields.update(changes)
    return WireItem(**fields)


def test_item_checks_name_the_result():
    check_item(wire(), 5)
    check_item(wire(command=int(Command.DO_CHANGE_SPEED), frame=2, x=0.0, y=0.0, z=math.nan), 5)
    for changes, result in (
        ({"x": 90.5}, M.MAV_MISSION_INVALID_PARAM5_X),
        ({"x": math.nan}, M.MAV_MISSION_INVALID_PARAM5_X),
        ({"y": 200.0}, M.MAV_MISSION_INVALID_PARAM6_Y),
        ({"z": math.inf}, M.MAV_MISSION_INVALID_PARAM7),
        ({"frame": 1}, M.MAV_MISSION_UNSUPPORTED_FRAME),
        ({"frame": 2}, M.MAV_MISSION_UNSUPPORTED_FRAME),  # a waypoint needs a position
        ({"command": 183}, M.MAV_MISSION_UNSUPPORTED),
        ({"command": 177, "frame": 2, "param1": 9.0}, M.MAV_MISSION_INVALID_PARAM1),
    ):
        with pytest.raises(MissionRefusedError) as refused:
            check_item(wire(**changes), 5)
        assert refused.value.result == result, changes


def test_items_convert_both_ways():
    absolute = to_mission_item(wire(frame=0, z=2079.0), HOME, 1)
    assert absolute.alt_m == pytest.approx(300.0)  # MSL -> above home
    relative = to_mission_item(wire(), HOME, 1)
    assert (relative.lat_deg, relative.alt_m, relative.param4) == (35.1, 300.0, 0.0)
    jump = to_mission_item(wire(command=177, frame=2, param1=3.0, param2=2.0), HOME, 1)
    assert jump.param1 == 2.0  # the wire's seq 3 is the autopilot's item 2 (home at 0)
    back = from_mission_item(3, MissionItem(177, param1=2.0, param2=2.0), 1)
    assert (back.param1, back.frame) == (3.0, 2)


def test_statustext_chunks_long_texts():
    assert len(statustext(6, "short", 1)) == 1
    chunks = statustext(6, "x" * 120, 7)
    assert [c.chunk_seq for c in chunks] == [0, 1, 2]
    assert all(c.id == 7 for c in chunks)
    assert "".join(str(c.text) for c in chunks) == "x" * 120


def test_the_vehicle_refuses_bad_options_naming_them():
    with pytest.raises(ValueError, match="sysid 255"):
        MavlinkVehicle([], sysid=255)
    with pytest.raises(ValueError, match="compid 190"):
        MavlinkVehicle([], compid=190)
    with pytest.raises(ValueError, match="identity 'apm'"):
        MavlinkVehicle([], identity="apm")
    with pytest.raises(ValueError, match=re.escape("udpin:127.0.0.1")):
        MavlinkVehicle(["udpin:127.0.0.1"])
    first = MavlinkVehicle(["udpin:127.0.0.1:0"])
    taken = first.endpoints[0].local_address
    assert taken is not None
    try:
        with pytest.raises(OSError, match=re.escape(f"udpin:127.0.0.1:{taken[1]}")):
            MavlinkVehicle(["tcpin:127.0.0.1:0", f"udpin:127.0.0.1:{taken[1]}"])
    finally:
        first.close()


def test_landed_state_follows_the_takeoff_and_landing_phases():
    on_ground, in_air = M.MAV_LANDED_STATE_ON_GROUND, M.MAV_LANDED_STATE_IN_AIR
    assert landed_state(False, None) == on_ground
    assert landed_state(True, None) == in_air
    assert landed_state(True, "gps-hold") == in_air  # a phase that is neither
    for phase in (TakeoffPhase.ROLL, TakeoffPhase.CLIMB):
        for air in (False, True):
            assert landed_state(air, phase.value) == M.MAV_LANDED_STATE_TAKEOFF
    assert landed_state(True, TakeoffPhase.DONE.value) == in_air
    for phase in (LandPhase.APPROACH, LandPhase.FLARE, LandPhase.ROLLOUT):
        assert landed_state(phase is not LandPhase.ROLLOUT, phase.value) == (
            M.MAV_LANDED_STATE_LANDING
        )
    assert landed_state(False, LandPhase.STOPPED.value) == on_ground


def test_one_url_parser_with_each_links_port_rule():
    assert parse_link_url("udpin:0.0.0.0:0", KINDS, LISTENING_KINDS) == LinkUrl(
        "udpin", "0.0.0.0", 0
    )
    with pytest.raises(LinkUrlError, match="needs the port") as refused:
        parse_link_url("udpin:0.0.0.0:0", KINDS)  # a link that never binds any free port
    assert refused.value.problem is UrlProblem.PORT
    with pytest.raises(LinkUrlError, match="expected tcp:HOST:PORT"):
        parse_link_url("udp:127.0.0.1:4560", ("tcp",))
    assert (
        str(parse_link_url("tcp:::1:5760", ("tcp",))) == "tcp:::1:5760"
    )  # host up to the last colon
