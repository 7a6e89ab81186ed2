"""A FAKE PX4 SITL (``bin/px4``) for the PX4 launcher's tests: PX4's command line, both links.

A real PX4 is not built on CI machines (README: ArduPilot, building the
autopilots), so bridge.px4.launch is tested against this stand-in. It takes PX4's
arguments (``-d -i N -w WORKDIR ETC_DIR``) and environment (PX4_SYS_AUTOSTART,
PX4_SIM_HOST_ADDR), connects to the simulator on TCP 4560 + N and answers every
HIL_SENSOR (tests/support/px4_peer.py), and speaks MAVLink 2 to UDP 14540 + N as
PX4's offboard link does: HEARTBEATs (PX4, its custom mode, armed), SYS_STATUS,
GLOBAL_POSITION_INT, "Ready for takeoff!" once its parameters were set, PARAM_SET
echoed by PARAM_VALUE, the mission upload (seq 0 is the first item), DO_SET_MODE
and arming, then one MISSION_ITEM_REACHED per item every FAKE_REACH_SENSORS
sensors. It starts a child of its own (``sleep``) to show that the launcher stops
its whole process group, and writes what it saw to ``$FAKE_PX4_REPORT`` (JSON).
"""

import argparse
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).parent))
from px4_peer import Px4Peer
from pymavlink.dialects.v20 import common as mavlink

FAKE_REACH_SENSORS = 250
STATUS_EVERY_SENSORS = 125  # 2 Hz of simulated time


class Udp:
    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.to = ("127.0.0.1", port)
        self.mav = mavlink.MAVLink(self, srcSystem=1, srcComponent=1)

    def write(self, data: bytes) -> None:
        self.sock.sendto(data, self.to)

    def poll(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, ConnectionRefusedError):
                return out
            out += self.mav.parse_buffer(data) or []


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("-d", action="store_true")
    parser.add_argument("-i", type=int, default=0)
    parser.add_argument("-w")
    parser.add_argument("etc")
    args = parser.parse_args()
    child = subprocess.Popen(["sleep", "300"])
    report: dict = {
        "argv": sys.argv[1:], "pid": os.getpid(), "child": child.pid, "cwd": os.getcwd(),
        "autostart": os.environ.get("PX4_SYS_AUTOSTART"), "params": {}, "mission": [],
    }  # fmt: skip
    path = os.environ.get("FAKE_PX4_REPORT")

    def save() -> None:
        if path:
            Path(path).write_text(json.dumps(report))

    save()
    peer = Px4Peer(4560 + args.i)
    peer.start()
    udp = Udp(14540 + args.i)
    mode, expected, reached_at, seen, next_seq = 0, 0, None, 0, 0
    while peer.pump():
        sensors = len(peer.log.sensor_time_usec)
        for message in udp.poll():
            kind = message.get_type()
            if kind == "PARAM_SET":
                report["params"][message.param_id] = message.param_value
                udp.mav.param_value_send(
                    message.param_id.encode(), message.param_value, message.param_type, 1, 0
                )
                save()
            elif kind == "MISSION_COUNT":
                expected, report["mission"] = message.count, []
                udp.mav.mission_request_int_send(245, 190, 0, 0)
            elif kind == "MISSION_ITEM_INT":
                report["mission"].append([message.seq, message.command, message.x, message.y])
                if message.seq + 1 < expected:
                    udp.mav.mission_request_int_send(245, 190, message.seq + 1, 0)
                else:
                    udp.mav.mission_ack_send(245, 190, 0, 0)
                save()
            elif kind == "COMMAND_LONG":
                if message.command == 176:
                    mode = (int(message.param2) << 16) | (int(message.param3) << 24)
                    report.setdefault("modes", []).append(mode)
                    save()
                elif message.command == 400:
                    peer.armed = bool(report["params"]) and bool(expected)
                    save()
                udp.mav.command_ack_send(message.command, 0)
        if mode == (4 << 16) | (4 << 24) and peer.armed and reached_at is None:
            reached_at = sensors  # (the mission runs from here)
        if sensors - seen >= STATUS_EVERY_SENSORS:
            seen = sensors
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (128 if peer.armed else 0)
            udp.mav.heartbeat_send(1, 12, base, mode, 4)
            udp.mav.sys_status_send(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
            udp.mav.global_position_int_send(0, 350844000, -1066504000, 1632000, 0, 0, 0, 0, 0)
            if report["params"]:
                udp.mav.statustext_send(6, b"Ready for takeoff!")
        due = reached_at is not None and sensors >= reached_at + next_seq * FAKE_REACH_SENSORS
        if due and next_seq < expected:
            udp.mav.mission_item_reached_send(next_seq)
            next_seq += 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
