"""The mission protocol (bridge/vehicle/mission_protocol.py) refuses items out of range.

Issue 13 defect 5: DO_CHANGE_SPEED in an upload takes the check of the command
(``AutopilotParams.airspeed_refusal``), a GUIDED target (current = 2) the position
ranges of a mission item; each refusal carries its MAV_MISSION_* result and the
mission flown before stays.
"""

from typing import Any

import pytest

from bridge.mavlink.dialect import mavlink
from bridge.vehicle.mission_protocol import MissionHost, MissionProtocol
from sitl.autopilot.mission.executor import Command, MissionItem
from sitl.autopilot.params import C172_PARAMS
from sitl.geodesy import LocalFrame

HOME = LocalFrame(35.0, -106.0, 1779.0)
OWN = (1, 1)
REL_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
FRAME_MISSION = mavlink.MAV_FRAME_MISSION


class Host:
    """A vehicle's side for the protocol: records what it is given and sends."""

    def __init__(self) -> None:
        self.replies: list[Any] = []
        self.missions: list[list[MissionItem]] = []
        self.targets: list[tuple[float, float, float]] = []
        self.texts: list[str] = []

    def host(self) -> MissionHost:
        return MissionHost(
            reply=lambda peer, message: self.replies.append(message),
            apply=lambda items: self.missions.append(items),
            home=lambda: HOME,
            current=lambda: None,
            set_current=lambda index: None,
            guided=lambda lat, lon, alt: self.targets.append((lat, lon, alt)),
            text=self.texts.append,
            params=lambda: C172_PARAMS,
        )

    def acks(self) -> list[int]:
        return [m.type for m in self.replies if m.get_type() == "MISSION_ACK"]


class FakePeer:
    """A client by its ids (hashable, as the protocol keys uploads by peer)."""

    system_id = 255
    component_id = 190


PEER: Any = FakePeer()


def item(seq: int, command: int, frame: int = REL_INT, current: int = 0, **fields: float) -> Any:
    values = {"param1": 0.0, "param2": 0.0, "param3": 0.0, "param4": 0.0, "x": 0, "y": 0, "z": 0.0}
    values.update(fields)
    return mavlink.MAVLink_mission_item_int_message(
        *OWN, seq, frame, command, current, 1,
        values["param1"], values["param2"], values["param3"], values["param4"],
        int(values["x"]), int(values["y"]), values["z"], mavlink.MAV_MISSION_TYPE_MISSION,
    )  # fmt: skip


def upload(protocol: MissionProtocol, items: list[Any]) -> None:
    protocol.handle(
        PEER,
        mavlink.MAVLink_mission_count_message(*OWN, len(items), mavlink.MAV_MISSION_TYPE_MISSION),
    )
    for message in items:
        protocol.handle(PEER, message)


def waypoint(seq: int) -> Any:
    return item(seq, int(Command.NAV_WAYPOINT), x=35.1e7, y=-106.1e7, z=300.0)


def speed(seq: int, mps: float) -> Any:
    return item(seq, int(Command.DO_CHANGE_SPEED), FRAME_MISSION, param1=0.0, param2=mps)


def test_a_change_speed_out_of_the_command_range_is_refused_and_the_mission_stays():
    host = Host()
    protocol = MissionProtocol(host.host(), home_at_seq0=False, own_ids=OWN)
    upload(protocol, [waypoint(0), speed(1, 45.0), waypoint(2)])
    assert host.acks() == [mavlink.MAV_MISSION_ACCEPTED]
    flown = list(protocol.wire)
    for bad in (3.4e38, C172_PARAMS.max_airspeed_mps + 1.0, 0.0):
        upload(protocol, [waypoint(0), speed(1, bad), waypoint(2)])
        assert host.acks()[-1] == mavlink.MAV_MISSION_INVALID_PARAM2, bad
        assert "outside" in host.texts[-1]
    assert len(host.missions) == 1 and protocol.wire == flown
    upload(protocol, [waypoint(0), speed(1, -1.0)])  # -1: no change
    assert host.acks()[-1] == mavlink.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize(
    ("fields", "result"),
    [
        ({"x": 35.1e7, "y": 214.7e7, "z": 100.0}, mavlink.MAV_MISSION_INVALID_PARAM6_Y),
        ({"x": 91.0e7, "y": -106.1e7, "z": 100.0}, mavlink.MAV_MISSION_INVALID_PARAM5_X),
        ({"x": 35.1e7, "y": -106.1e7, "z": 3.4e38}, mavlink.MAV_MISSION_INVALID_PARAM7),
        ({"x": 35.1e7, "y": -106.1e7, "z": float("nan")}, mavlink.MAV_MISSION_INVALID_PARAM7),
    ],
)
def test_a_guided_target_out_of_range_is_refused(fields, result):
    host = Host()
    protocol = MissionProtocol(host.host(), home_at_seq0=False, own_ids=OWN)
    protocol.handle(PEER, item(0, int(Command.NAV_WAYPOINT), current=2, **fields))
    assert host.acks() == [result]
    assert host.targets == []


def test_a_guided_target_in_range_is_flown():
    host = Host()
    protocol = MissionProtocol(host.host(), home_at_seq0=False, own_ids=OWN)
    protocol.handle(PEER, item(0, 16, current=2, x=35.1e7, y=-106.1e7, z=100.0))
    protocol.handle(PEER, item(0, 16, current=3, x=0, y=0, z=150.0))  # altitude only
    assert host.acks() == [mavlink.MAV_MISSION_ACCEPTED] * 2
    assert host.targets[0] == pytest.approx((35.1, -106.1, 100.0))
    assert host.targets[1][2] == 150.0


def test_a_command_without_a_position_keeps_none():
    # a DO_CHANGE_SPEED sent in a global frame with x/y set: no waypoint to fly or show
    host = Host()
    protocol = MissionProtocol(host.host(), home_at_seq0=False, own_ids=OWN)
    stray = item(1, int(Command.DO_CHANGE_SPEED), param1=0.0, param2=45.0, x=-198.78e7, y=5e7)
    upload(protocol, [waypoint(0), stray, waypoint(2)])
    assert host.acks() == [mavlink.MAV_MISSION_ACCEPTED]
    change = host.missions[-1][1]
    assert change.command == Command.DO_CHANGE_SPEED and change.param2 == 45.0
    assert (change.lat_deg, change.lon_deg, change.alt_m) == (0.0, 0.0, 0.0)
    assert host.missions[-1][0].lat_deg == pytest.approx(35.1)
