"""Mission files: QGC .plan and QGC WPL 110 read, written and refused; the shipped missions.

Round trips write and read every kind of item; malformed files are refused naming the
file, the line or JSON field, and the reason; pymavlink's own waypoint loader reads
what we write and we read what it writes; every file under missions/ is checked for
its geometry (the 20 km circuit, the KAEG runway pattern, the survey lines) and for
the keys QGroundControl's loaders require.
"""

import copy
import importlib.util
import itertools
import json
import math
from pathlib import Path

import pytest
from pymavlink import mavutil, mavwp

from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.mission.files import load_mission, save_mission, takeoff_course_rad
from sitl.autopilot.mission.mission_file import MissionFile, MissionFileError
from sitl.autopilot.mission.plan import format_plan, parse_plan, plan_json, read_plan, write_plan
from sitl.autopilot.mission.wpl import (
    format_waypoints,
    parse_waypoints,
    read_waypoints,
    write_waypoints,
)
from sitl.geodesy import LocalFrame

MISSIONS = Path(__file__).resolve().parents[4] / "missions"
HOME = (35.0844, -106.6504, 1632.0)
EARTH_RADIUS_M = 6371008.8  # IUGG mean radius: an independent check of distances


def haversine_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    lat1, lon1, lat2, lon2 = map(math.radians, (*a, *b))
    h = (
        math.sin((lat2 - lat1) / 2) ** 2
        + math.cos(lat1) * math.cos(lat2) * math.sin((lon2 - lon1) / 2) ** 2
    )
    return 2 * EARTH_RADIUS_M * math.asin(math.sqrt(h))


def every_kind_of_item() -> MissionFile:
    lat, lon = HOME[0], HOME[1]
    items = (
        MissionItem(Command.DO_CHANGE_SPEED, param1=0, param2=42.5, param3=-1),
        MissionItem(Command.NAV_TAKEOFF, lat + 0.01, lon, 150.0, param1=10.0),
        MissionItem.waypoint(lat + 0.02, lon + 0.01, 300.25, param1=5.0, param2=80.0),
        MissionItem(Command.NAV_LOITER_TURNS, lat, lon + 0.02, 320.0, param1=2, param3=-250.0),
        MissionItem(Command.NAV_LOITER_TIME, lat - 0.01, lon, 330.0, param1=60.0, param3=300.0),
        MissionItem(Command.DO_JUMP, param1=2, param2=3),
        MissionItem(Command.DO_SET_HOME, lat + 0.001, lon - 0.001, 1.5, param1=0),
        MissionItem(Command.DO_SET_HOME, param1=1),
        MissionItem(206, 0.0, 0.0, 0.0, param1=25.0, param3=1.0),  # DO_SET_CAM_TRIGG_DIST
        MissionItem(195, lat + 0.003, lon + 0.004, 50.0),  # DO_SET_ROI_LOCATION
        MissionItem(Command.NAV_LOITER_UNLIM, lat, lon, 400.0, param3=-500.0),
        MissionItem(Command.NAV_LAND, lat + 0.0123456, lon - 0.0654321, 0.0),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH),
    )
    return MissionFile(items, HOME, 50.0)


# --- round trips


@pytest.mark.parametrize("suffix", [".plan", ".waypoints"])
def test_write_then_read_gives_the_same_items(tmp_path, suffix):
    mission = every_kind_of_item()
    path = tmp_path / f"m{suffix}"
    save_mission(path, mission)
    back = load_mission(path)
    assert back.items == mission.items
    assert back.home == mission.home
    assert back.source == path
    if suffix == ".plan":
        assert back == mission  # cruise speed, geofence and rally points too
    else:
        assert back.cruise_speed_mps is None  # WPL has no place for it


def test_plan_to_waypoints_to_plan(tmp_path):
    mission = every_kind_of_item()
    write_plan(tmp_path / "a.plan", mission)
    write_waypoints(tmp_path / "b.waypoints", read_plan(tmp_path / "a.plan"))
    again = read_waypoints(tmp_path / "b.waypoints")
    write_plan(tmp_path / "c.plan", MissionFile(again.items, again.home, 50.0))
    assert (tmp_path / "a.plan").read_text() == (tmp_path / "c.plan").read_text()


def test_do_jump_targets_count_the_home_in_the_files():
    mission = every_kind_of_item()
    plan = plan_json(mission)
    jump = plan["mission"]["items"][5]
    assert jump["command"] == Command.DO_JUMP
    # our index 2 (the third item) is QGC's doJumpId 3 and WPL sequence number 3
    assert jump["params"][0] == 3.0
    assert plan["mission"]["items"][2]["doJumpId"] == 3
    line = format_waypoints(mission).splitlines()[7].split("\t")  # header, home, items
    assert (line[0], line[3], line[4]) == ("6", "177", "3")


def test_geofence_and_rally_points_are_kept(tmp_path):
    plan = plan_json(every_kind_of_item())
    plan["geoFence"]["circles"] = [
        {"circle": {"center": [35.0, -106.6], "radius": 5000}, "inclusion": True, "version": 1}
    ]
    plan["rallyPoints"]["points"] = [[35.01, -106.61, 100]]
    mission = parse_plan(json.dumps(plan))
    write_plan(tmp_path / "x.plan", mission)
    again = json.loads((tmp_path / "x.plan").read_text())
    assert again["geoFence"] == plan["geoFence"]
    assert again["rallyPoints"] == plan["rallyPoints"]


# --- frames and altitudes


def wpl(*rows: str, home: str = "0 1 0 16 0 0 0 0 35.0844 -106.6504 1632 1") -> str:
    """A WPL 110 text: the header, the home line, ``rows`` (columns written with spaces)."""
    return "\n".join(["QGC WPL 110", *(r.replace(" ", "\t") for r in (home, *rows))]) + "\n"


@pytest.mark.parametrize("frame", [0, 5])
def test_absolute_altitudes_become_altitudes_above_home(frame):
    mission = parse_waypoints(wpl(f"1 0 {frame} 16 0 0 0 0 35.1 -106.6 2632.5 1"))
    assert mission.items[0].alt_m == pytest.approx(1000.5)


@pytest.mark.parametrize("frame", [3, 6])
def test_relative_altitudes_are_kept(frame):
    mission = parse_waypoints(wpl(f"1 0 {frame} 16 0 0 0 0 35.1 -106.6 1000 1"))
    assert mission.items[0] == MissionItem.waypoint(35.1, -106.6, 1000.0)


def test_absolute_altitude_without_a_home_is_refused():
    text = wpl(
        "1\t0\t0\t16\t0\t0\t0\t0\t35.1\t-106.6\t2632\t1", home="0 1 0 16" + "\t0" * 7 + "\t1"
    )
    with pytest.raises(MissionFileError, match=r"line 3: .*no home altitude"):
        parse_waypoints(text, "x.waypoints")
    relative = parse_waypoints(
        text.replace("\t0\t16\t0\t0\t0\t0\t35.1", "\t3\t16\t0\t0\t0\t0\t35.1")
    )
    assert relative.home is None and relative.items[0].alt_m == 2632.0


def test_a_plan_in_absolute_frames_uses_the_planned_home_altitude():
    plan = plan_json(every_kind_of_item())
    entry = plan["mission"]["items"][2]
    entry["frame"] = 0
    entry["params"][6] = 1632.0 + 300.25
    entry["AltitudeMode"] = 2  # absolute
    assert parse_plan(json.dumps(plan)).items[2].alt_m == pytest.approx(300.25)


@pytest.mark.parametrize(
    ("frame", "reason"),
    [
        (10, "frame 10 (GLOBAL_TERRAIN_ALT) is not supported: altitudes above terrain need"),
        (11, "frame 11 (GLOBAL_TERRAIN_ALT_INT) is not supported: altitudes above terrain"),
        (1, "frame 1 (LOCAL_NED) is not supported (use 3 GLOBAL_RELATIVE_ALT, 0 GLOBAL"),
        (2, "NAV_WAYPOINT needs a position but has frame 2 (MISSION)"),
        (42, "frame 42 (unknown) is not supported"),
    ],
)
def test_frames_we_cannot_fly_are_refused_with_the_reason(frame, reason):
    with pytest.raises(MissionFileError) as refused:
        parse_waypoints(wpl(f"1 0 {frame} 16 0 0 0 0 35.1 -106.6 1000 1"), "f.waypoints")
    assert str(refused.value).startswith(f"f.waypoints: line 3: {reason}")


def test_items_without_a_position_ignore_their_frame():
    mission = parse_waypoints(wpl("1 0 10 20 0 0 0 0 35 -106 100 1", "2 0 1 178 0 30 -1 0 0 0 0 1"))
    assert mission.items == (
        MissionItem(Command.NAV_RETURN_TO_LAUNCH),
        MissionItem(Command.DO_CHANGE_SPEED, param1=0, param2=30, param3=-1),
    )


def test_do_items_in_any_global_frame_keep_no_position():
    mission = parse_waypoints(
        wpl(
            "1\t0\t0\t178\t0\t35\t-1\t0\t0\t0\t0\t1",  # DO_CHANGE_SPEED in frame 0 (MAVProxy)
            "2\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1",  # RTL in frame 3
            "3\t0\t0\t183\t1\t1500\t0\t0\t0\t0\t0\t1",  # DO_SET_SERVO (unknown to us)
        )
    )
    assert mission.items == (
        MissionItem(Command.DO_CHANGE_SPEED, param1=0, param2=35, param3=-1),
        MissionItem(Command.NAV_RETURN_TO_LAUNCH),
        MissionItem(183, param1=1, param2=1500),
    )


def test_nan_and_null_params_read_as_zero():
    mission = parse_waypoints(wpl("1 0 3 16 nan 0 0 nan 35.1 -106.6 1000 1"))
    assert mission.items[0] == MissionItem.waypoint(35.1, -106.6, 1000.0)
    plan = plan_json(every_kind_of_item())
    plan["mission"]["items"][2]["params"][3] = None  # QGC's "yaw unchanged"
    assert parse_plan(json.dumps(plan)).items[2].param4 == 0.0


def test_a_takeoff_may_leave_its_position_unset():
    plan = plan_json(every_kind_of_item())
    plan["mission"]["items"][1]["params"][4:6] = [None, None]
    item = parse_plan(json.dumps(plan)).items[1]
    assert (item.command, item.lat_deg, item.lon_deg, item.alt_m) == (22, 0.0, 0.0, 150.0)


# --- malformed .plan


def plan_error(mutate, name="bad.plan") -> str:
    """The message refusing the plan of every_kind_of_item() after ``mutate``."""
    plan = plan_json(every_kind_of_item())
    mutate(plan)
    with pytest.raises(MissionFileError) as refused:
        parse_plan(json.dumps(plan), name)
    return str(refused.value)


def setter(path: str, value):
    """A mutation setting the field at ``path`` ("mission.items[3].params[4]") to ``value``."""

    def mutate(plan):
        keys = [
            int(k) if k.isdigit() else k for k in path.replace("[", ".").replace("]", "").split(".")
        ]
        target = plan
        for key in keys[:-1]:
            target = target[key]
        if value is KeyError:
            del target[keys[-1]]
        else:
            target[keys[-1]] = value

    return mutate


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("fileType", "Mission", "fileType: 'Mission': not a QGC plan (expected 'Plan')"),
        ("version", 2, "version: plan file version 2 (only 1 is known)"),
        ("groundStation", KeyError, "groundStation: missing string field"),
        ("mission.version", 1, "mission.version: mission version 1 (only 2 is known)"),
        ("mission.items", KeyError, "mission.items: missing array field"),
        ("mission.firmwareType", "px4", 'mission.firmwareType: expected an int, found "px4"'),
        (
            "mission.plannedHomePosition",
            [35.0, -106.0],
            "mission.plannedHomePosition: expected [lat, lon, alt MSL], found 2 values",
        ),
        (
            "mission.plannedHomePosition[0]",
            91.0,
            "mission.plannedHomePosition[0]: latitude 91.0 out of range",
        ),
        (
            "mission.items[3].params[4]",
            95.0,
            "mission.items[3].params[4]: latitude 95.0 out of range [-90, 90] deg",
        ),
        (
            "mission.items[2].params[5]",
            -200.5,
            "mission.items[2].params[5]: longitude -200.5 out of range [-180, 180] deg",
        ),
        (
            "mission.items[2].params[4]",
            None,
            "mission.items[2].params[4]: latitude missing (null or NaN) for NAV_WAYPOINT",
        ),
        (
            "mission.items[11].params[6]",
            None,
            "mission.items[11].params[6]: altitude missing (null or NaN) for NAV_LAND",
        ),
        (
            "mission.items[2].params[2]",
            "abc",
            'mission.items[2].params[2]: expected a number, found "abc"',
        ),
        (
            "mission.items[2].params[1]",
            True,
            "mission.items[2].params[1]: expected a number, found true",
        ),
        (
            "mission.items[2].params",
            [0, 0, 0, 0, 35, -106],
            "mission.items[2].params: expected 7 values, found 6",
        ),
        (
            "mission.items[4].autoContinue",
            KeyError,
            "mission.items[4].autoContinue: missing bool field",
        ),
        ("mission.items[4].command", 16.5, "mission.items[4].command: expected an int, found 16.5"),
        (
            "mission.items[4].frame",
            10,
            "mission.items[4]: frame 10 (GLOBAL_TERRAIN_ALT) is not supported",
        ),
        (
            "mission.items[0].type",
            "Simple",
            "mission.items[0].type: 'Simple': expected 'SimpleItem' or 'ComplexItem'",
        ),
        (
            "mission.items[5].params[0]",
            99,
            "mission.items[5].params[0]: DO_JUMP to doJumpId 99: no item has it",
        ),
        (
            "mission.items[2].Altitude",
            KeyError,
            "mission.items[2]: AltitudeMode, AMSLAltAboveTerrain given without Altitude",
        ),
        ("mission.cruiseSpeed", -3, "mission.cruiseSpeed: -3.0 m/s: a speed must be > 0"),
    ],
)
def test_a_malformed_plan_is_refused_naming_the_field(path, value, message):
    assert plan_error(setter(path, value)).startswith(f"bad.plan: {message}")


def test_bad_json_names_the_line_and_column():
    text = format_plan(every_kind_of_item()).replace(
        '"version": 2\n    },', '"version": 2\n    }', 1
    )
    with pytest.raises(
        MissionFileError, match=r"^x\.plan: line \d+ column \d+: bad JSON: Expecting"
    ):
        parse_plan(text, "x.plan")


def test_nan_is_not_json():
    text = format_plan(every_kind_of_item()).replace("300.25", "NaN", 1)
    with pytest.raises(MissionFileError, match=r"x\.plan: bad JSON: NaN is not JSON"):
        parse_plan(text, "x.plan")


def test_a_plan_must_be_an_object():
    with pytest.raises(MissionFileError, match=r"x\.plan: \(top level\): expected a JSON object"):
        parse_plan("[1, 2]", "x.plan")


def test_a_duplicate_do_jump_target_is_ambiguous():
    def mutate(plan):
        plan["mission"]["items"][3]["doJumpId"] = 3

    assert "DO_JUMP to doJumpId 3: more than one item has it" in plan_error(mutate)


# --- QGC complex items

SURVEY_ITEMS = [
    {"autoContinue": True, "command": 16, "doJumpId": 2, "frame": 3,
     "params": [0, 0, 0, None, 35.101, -106.66, 400], "type": "SimpleItem"},
    {"autoContinue": True, "command": 206, "doJumpId": 3, "frame": 2,
     "params": [25, 0, 1, 0, 0, 0, 0], "type": "SimpleItem"},
    {"autoContinue": True, "command": 16, "doJumpId": 4, "frame": 3,
     "params": [0, 0, 0, None, 35.11, -106.66, 400], "type": "SimpleItem"},
]  # fmt: skip


def survey_plan(transect: dict) -> dict:
    plan = plan_json(MissionFile((MissionItem.waypoint(35.1, -106.65, 400.0),), HOME))
    plan["mission"]["items"].append(
        {
            "type": "ComplexItem",
            "complexItemType": "survey",
            "version": 5,
            "angle": 0,
            "polygon": [[35.1, -106.66], [35.11, -106.66], [35.11, -106.65]],
            "TransectStyleComplexItem": transect,
        }
    )
    plan["mission"]["items"].append(
        {"autoContinue": True, "command": 177, "doJumpId": 5, "frame": 2,
         "params": [4, 1, 0, 0, 0, 0, 0], "type": "SimpleItem"}
    )  # fmt: skip
    return plan


def test_a_survey_complex_item_is_expanded_from_its_saved_items():
    mission = parse_plan(json.dumps(survey_plan({"Items": SURVEY_ITEMS, "version": 2})))
    assert [item.command for item in mission.items] == [16, 16, 206, 16, 177]
    assert mission.items[3] == MissionItem.waypoint(35.11, -106.66, 400.0)
    assert mission.items[4].param1 == 3.0  # doJumpId 4 is the fourth item: index 3


def test_a_complex_item_without_items_is_refused_naming_it():
    plan = survey_plan({"CameraCalc": {}})
    plan["mission"]["items"][1]["complexItemType"] = "fwLandingPattern"
    with pytest.raises(MissionFileError) as refused:
        parse_plan(json.dumps(plan), "land.plan")
    assert str(refused.value).startswith(
        "land.plan: mission.items[1]: ComplexItem 'fwLandingPattern' is not supported"
    )


def test_a_bad_item_inside_a_survey_is_named_by_its_path():
    items = copy.deepcopy(SURVEY_ITEMS)
    items[2]["params"][4] = 123.0
    with pytest.raises(MissionFileError) as refused:
        parse_plan(json.dumps(survey_plan({"Items": items})), "s.plan")
    assert str(refused.value) == (
        "s.plan: mission.items[1].TransectStyleComplexItem.Items[2].params[4]: "
        "latitude 123.0 out of range [-90, 90] deg"
    )


# --- malformed WPL


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "line 1: expected 'QGC WPL 110', found an empty file"),
        ("QGC WPL 120\n", "line 1: expected 'QGC WPL 110', found 'QGC WPL 120'"),
        ("QGC WPL 110\n", "no home line (line 0 of the mission)"),
        (wpl("1 0 3 16 0 0 0 35.1 -106.6 1000 1"), "line 3: expected 12 tab-separated columns"),
        (wpl("2 0 3 16 0 0 0 0 35.1 -106.6 1000 1"), "line 3: INDEX 2 where 1 was expected"),
        (wpl("1 0 3 16 0 0 0 0 abc -106.6 1000 1"), "line 3: LAT 'abc' is not a number"),
        (wpl("1 0 3 16x 0 0 0 0 35.1 -106.6 1000 1"), "line 3: COMMAND '16x' is not an integer"),
        (wpl("1 0 3 16 0 0 0 0 -90.5 -106.6 1000 1"), "line 3 LAT: latitude -90.5 out of range"),
        (wpl("1 0 3 16 0 0 0 0 35.1 180.1 1000 1"), "line 3 LON: longitude 180.1 out of range"),
        (wpl("1 0 3 16 0 0 0 0 35.1 -106.6 nan 1\n"), "line 3 ALT: altitude missing"),
        (wpl("1 0 3 16 0 0 0 0 35.1 -106.6 inf 1"), "line 3 ALT: altitude is not finite"),
        (wpl("1 2 3 16 0 0 0 0 35.1 -106.6 1000 1"), "line 3: CURRENT 2 out of range"),
        (wpl("1 0 3 177 0 1 0 0 0 0 0 1"), "line 3 P1: DO_JUMP to sequence number 0: no such"),
        (wpl("1 0 3 177 5 1 0 0 0 0 0 1"), "line 3 P1: DO_JUMP to sequence number 5: no such"),
        (
            wpl(home="0 1 3 16 0 0 0 0 35.08 -106.65 0 1"),
            "line 2: the home (index 0) must be in frame 0",
        ),
    ],
)
def test_a_malformed_waypoint_file_is_refused_naming_the_line(text, message):
    with pytest.raises(MissionFileError) as refused:
        parse_waypoints(text, "w.waypoints")
    assert str(refused.value).startswith(f"w.waypoints: {message}")
    assert isinstance(refused.value, ValueError)


def test_comments_blank_lines_and_spaces_are_accepted():
    text = "QGC WPL 110\n# home\n0 1 0 16 0 0 0 0 35.0844 -106.6504 1632 1\n\n" + (
        "1  0  3  16  0  0  0  0  35.1  -106.6  1000  1\n"
    )
    mission = parse_waypoints(text)
    assert mission.items == (MissionItem.waypoint(35.1, -106.6, 1000.0),)


# --- pymavlink's loader, an independent reader and writer of WPL 110


def test_pymavlink_reads_what_we_write(tmp_path):
    mission = every_kind_of_item()
    write_waypoints(tmp_path / "m.waypoints", mission)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "m.waypoints")) == len(mission.items) + 1
    home = loader.wp(0)
    assert (home.frame, home.x, home.y, home.z) == (0, HOME[0], HOME[1], HOME[2])
    for seq, item in enumerate(mission.items, start=1):
        w = loader.wp(seq)
        assert w.command == item.command
        if item.command == Command.DO_JUMP:
            assert w.param1 == item.param1 + 1
        if w.frame == mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT:
            assert (w.x, w.y, w.z) == pytest.approx((item.lat_deg, item.lon_deg, item.alt_m))


def test_we_read_what_pymavlink_writes(tmp_path):
    loader = mavwp.MAVWPLoader()
    loader.load(str(MISSIONS / "kaeg-runway-circuit.waypoints"))
    loader.save(str(tmp_path / "saved.txt"))  # %f: six decimals
    ours = load_mission(MISSIONS / "kaeg-runway-circuit.waypoints")
    theirs = load_mission(tmp_path / "saved.txt")
    assert theirs.home == pytest.approx(ours.home, abs=1e-6)
    for a, b in zip(theirs.items, ours.items, strict=True):
        assert a.command == b.command
        assert (a.lat_deg, a.lon_deg, a.alt_m) == pytest.approx(
            (b.lat_deg, b.lon_deg, b.alt_m), abs=1e-6
        )


# --- load_mission, writers


def test_load_mission_dispatches_on_suffix_then_content(tmp_path):
    mission = every_kind_of_item()
    (tmp_path / "a.json").write_text(format_plan(mission))
    (tmp_path / "b.mission").write_text(format_waypoints(mission))
    assert load_mission(tmp_path / "a.json").items == mission.items
    assert load_mission(tmp_path / "b.mission").items == mission.items
    (tmp_path / "c.dat").write_text("hello\n")
    with pytest.raises(MissionFileError, match=r"c\.dat: neither a QGC plan"):
        load_mission(tmp_path / "c.dat")
    (tmp_path / "d.plan").write_text(format_waypoints(mission))  # a suffix that lies
    with pytest.raises(MissionFileError, match=r"d\.plan: line 1 column 1: bad JSON"):
        load_mission(tmp_path / "d.plan")


def test_a_missing_or_binary_file_is_refused_naming_it(tmp_path):
    with pytest.raises(MissionFileError, match=r"nope\.plan: no such file"):
        load_mission(tmp_path / "nope.plan")
    (tmp_path / "bin.waypoints").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(MissionFileError, match=r"bin\.waypoints: not UTF-8 text"):
        load_mission(tmp_path / "bin.waypoints")


def test_a_refused_write_leaves_the_old_file_alone(tmp_path):
    path = tmp_path / "m.plan"
    write_plan(path, every_kind_of_item())
    before = path.read_text()
    bad = MissionFile((MissionItem.waypoint(math.nan, 0.0, 100.0),), HOME)
    with pytest.raises(MissionFileError, match=r"m\.plan: item 0: non-finite value"):
        write_plan(path, bad)
    with pytest.raises(MissionFileError, match=r"m\.plan: home: a \.plan needs a home"):
        write_plan(path, MissionFile(every_kind_of_item().items, None))
    with pytest.raises(MissionFileError, match=r"DO_JUMP to item 7: no such item"):
        write_plan(path, MissionFile((MissionItem(Command.DO_JUMP, param1=7),), HOME))
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.plan"]  # no temporary left


def test_a_waypoint_file_without_home_writes_and_reads_no_home(tmp_path):
    mission = MissionFile((MissionItem.waypoint(35.1, -106.6, 100.0),), None)
    write_waypoints(tmp_path / "n.waypoints", mission)
    assert read_waypoints(tmp_path / "n.waypoints").home is None
    with pytest.raises(MissionFileError, match="no home position"):
        mission.local_frame()


# --- the shipped missions


def shipped() -> list[Path]:
    return sorted(p for p in MISSIONS.iterdir() if p.suffix in (".plan", ".waypoints"))


def test_every_shipped_file_loads():
    names = {p.name for p in shipped()}
    assert {"book-scenario.plan", "book-scenario.waypoints", "kaeg-runway-circuit.plan"} <= names
    assert "survey.plan" in names
    for path in shipped():
        mission = load_mission(path)
        assert mission.home is not None and mission.items, path


@pytest.mark.parametrize("stem", ["book-scenario", "kaeg-runway-circuit"])
def test_the_waypoint_twins_hold_the_same_mission(stem):
    plan = load_mission(MISSIONS / f"{stem}.plan")
    twin = load_mission(MISSIONS / f"{stem}.waypoints")
    assert (twin.home, twin.items) == (plan.home, plan.items)


def test_the_book_scenario_is_a_closed_20_km_circuit_at_1000_m_then_rtl():
    mission = load_mission(MISSIONS / "book-scenario.plan")
    assert mission.home == (35.0844, -106.6504, 1632.0)  # KABQ field elevation 5355 ft
    *waypoints, rtl = mission.items
    assert rtl.command == Command.NAV_RETURN_TO_LAUNCH
    assert len(waypoints) == 6 and all(w.command == Command.NAV_WAYPOINT for w in waypoints)
    assert waypoints[-1] == waypoints[0]  # closed
    assert len({(w.lat_deg, w.lon_deg) for w in waypoints}) == 5
    assert all(w.alt_m == 1000.0 for w in waypoints)
    legs = [
        haversine_m((a.lat_deg, a.lon_deg), (b.lat_deg, b.lon_deg))
        for a, b in itertools.pairwise(waypoints)
    ]
    assert sum(legs) == pytest.approx(20000.0, abs=2000.0)
    assert legs == pytest.approx([4000.0] * 5, rel=0.005)  # a regular pentagon
    centre = (sum(w.lat_deg for w in waypoints[:5]) / 5, sum(w.lon_deg for w in waypoints[:5]) / 5)
    assert haversine_m(centre, mission.home[:2]) < 20.0  # round the home
    assert mission.cruise_speed_mps == 50.0


def runway_coordinates(mission: MissionFile, lat: float, lon: float) -> tuple[float, float]:
    """Along runway 04 from the home (the threshold) and to its left [m]."""
    north, east = mission.local_frame().to_ne(lat, lon)
    heading = math.radians(40.0)
    along = north * math.cos(heading) + east * math.sin(heading)
    left = north * math.sin(heading) - east * math.cos(heading)
    return along, left


def test_the_kaeg_circuit_takes_off_flies_a_left_pattern_and_lands_on_the_centreline():
    mission = load_mission(MISSIONS / "kaeg-runway-circuit.plan")
    assert mission.home[2] == 1779.0  # KAEG 5837 ft
    # the home (runway 04's threshold) lies on the runway line through the ARP, 1127.5 m back
    arp_along, arp_left = runway_coordinates(mission, 35.1452, -106.7953)
    assert arp_along == pytest.approx(1127.5, abs=1.0) and abs(arp_left) < 1.0
    takeoff, *pattern, final, land = mission.items
    assert (takeoff.command, takeoff.param1, takeoff.alt_m) == (Command.NAV_TAKEOFF, 10.0, 150.0)
    assert math.degrees(takeoff_course_rad(mission)) == pytest.approx(40.0, abs=0.01)
    assert len(pattern) == 4 and all(w.command == Command.NAV_WAYPOINT for w in pattern)
    assert all(w.alt_m == pytest.approx(300.0, abs=50.0) for w in pattern)
    sides = [runway_coordinates(mission, w.lat_deg, w.lon_deg)[1] for w in pattern]
    assert sides[0] == pytest.approx(0.0, abs=1.0)  # upwind on the extended centreline
    assert all(side == pytest.approx(2000.0, abs=1.0) for side in sides[1:])  # left traffic
    final_along, final_left = runway_coordinates(mission, final.lat_deg, final.lon_deg)
    assert final_along == pytest.approx(-4000.0, abs=1.0) and abs(final_left) < 1.0
    assert land.command == Command.NAV_LAND and land.alt_m == 0.0
    land_along, land_left = runway_coordinates(mission, land.lat_deg, land.lon_deg)
    assert abs(land_left) < 10.0  # on the centreline
    assert 0.0 < land_along < 2255.0  # on the runway, past the threshold
    glide = math.degrees(math.atan2(final.alt_m, land_along - final_along))
    assert glide == pytest.approx(3.0, abs=0.1)


def test_the_survey_flies_six_parallel_3_km_lines_500_m_apart():
    mission = load_mission(MISSIONS / "survey.plan")
    speed, *lines, rtl = mission.items
    assert (speed.command, speed.param1, speed.param2) == (Command.DO_CHANGE_SPEED, 0.0, 40.0)
    assert rtl.command == Command.NAV_RETURN_TO_LAUNCH
    assert len(lines) == 12 and all(w.command == Command.NAV_WAYPOINT for w in lines)
    assert all(w.alt_m == 400.0 for w in lines)
    frame = mission.local_frame()
    ne = [frame.to_ne(w.lat_deg, w.lon_deg) for w in lines]
    for k in range(6):
        (n0, e0), (n1, e1) = ne[2 * k], ne[2 * k + 1]
        assert math.hypot(n1 - n0, e1 - e0) == pytest.approx(3000.0, abs=1.0)
        assert e1 == pytest.approx(e0, abs=0.5)  # north-south lines
        assert (n1 - n0) * (-1) ** k > 0  # alternately north and south
        if k:
            assert e0 - ne[2 * k - 1][1] == pytest.approx(-500.0, abs=0.5)  # next line west


def qgc_would_load(plan: dict) -> None:
    """The checks of QGC's loaders (JsonHelper, MissionController v2, MissionItem, ...)."""
    assert isinstance(plan["groundStation"], str)
    assert plan["fileType"] == "Plan" and plan["version"] == 1
    mission = plan["mission"]
    assert mission["version"] == 2
    assert isinstance(mission["firmwareType"], int) and mission["vehicleType"] == 1
    home = mission["plannedHomePosition"]
    assert len(home) == 3 and all(isinstance(v, float | int) for v in home)
    for key in ("cruiseSpeed", "hoverSpeed", "globalPlanAltitudeMode"):
        assert key not in mission or isinstance(mission[key], float | int)
    for item in mission["items"]:
        assert item["type"] == "SimpleItem"
        assert isinstance(item["frame"], int) and isinstance(item["command"], int)
        assert isinstance(item["autoContinue"], bool) and isinstance(item["doJumpId"], int)
        assert len(item["params"]) == 7
        assert all(p is None or isinstance(p, float | int) for p in item["params"])
        altitude = [k in item for k in ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain")]
        assert all(altitude) or not any(altitude)
    assert [item["doJumpId"] for item in mission["items"]] == list(
        range(1, len(mission["items"]) + 1)
    )
    fence = plan["geoFence"]
    assert fence["version"] == 2 and isinstance(fence["circles"], list)
    assert isinstance(fence["polygons"], list)
    rally = plan["rallyPoints"]
    assert rally["version"] == 2 and isinstance(rally["points"], list)


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.plan")), ids=lambda p: p.name)
def test_every_shipped_plan_has_what_qgc_requires(path):
    qgc_would_load(json.loads(path.read_text()))


def test_the_build_script_reproduces_the_shipped_files(tmp_path):
    spec = importlib.util.spec_from_file_location("build_missions", MISSIONS / "build_missions.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    written = module.build(tmp_path)
    assert {p.name for p in written} == {p.name for p in shipped()}
    for path in written:
        assert path.read_text() == (MISSIONS / path.name).read_text(), path.name


def test_local_frame_of_a_mission():
    mission = load_mission(MISSIONS / "book-scenario.plan")
    assert mission.local_frame() == LocalFrame(35.0844, -106.6504, 1632.0)
