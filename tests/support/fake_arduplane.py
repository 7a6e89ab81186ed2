"""A FAKE ArduPlane SITL for the launcher's tests: ArduPlane's command line, both its links.

A real ArduPlane cannot be built on a CI machine (README: ArduPilot), so the
launcher (bridge.ardupilot.launch) is tested against this stand-in. It takes
ArduPlane's arguments (``--model JSON:IP --sim-port-out PORT --defaults FILE -O
HOME -I N --serial0 tcp:0 -w --speedup S``), speaks the JSON link as ArduPilot
does (tests/support/ardupilot_peer.py, neutral pulses: the aircraft stays on the
runway) and serves MAVLink on TCP 5760 + 10 N: HEARTBEATs (ArduPlane, its custom
mode, armed flag), SYS_STATUS with the pre-arm bit healthy after
FAKE_READY_FRAMES frames, GPS_RAW_INT with a 3D fix, the mission upload
(MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ACK), DO_SET_MODE and
arming answered with COMMAND_ACK, then one MISSION_ITEM_REACHED per uploaded item
every FAKE_REACH_FRAMES frames. It starts a child of its own (``sleep``) to show
that the launcher stops its whole process group. It writes what it saw as JSON to
``$FAKE_ARDUPLANE_REPORT``: its arguments, its pid and its child's, the mission.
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
from ardupilot_peer import ArduPilotPeer, neutral
from pymavlink.dialects.v20 import ardupilotmega as mavlink

FAKE_READY_FRAMES = 500  # 2 s of simulated time before the pre-arm checks pass
FAKE_REACH_FRAMES = 250
AUTO = 10


class Gcs:
    """One TCP ground-station connection (the launcher's), MAVLink 2."""

    def __init__(self, port: int) -> None:
        self.server = socket.create_server(("127.0.0.1", port))
        self.server.setblocking(False)
        self.conn: socket.socket | None = None
        self.mav = mavlink.MAVLink(self, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True

    def write(self, data: bytes) -> None:
        if self.conn is not None:
            try:
                self.conn.sendall(data)
            except OSError:
                self.conn = None

    def poll(self) -> list:
        if self.conn is None:
            try:
                self.conn, _ = self.server.accept()
                self.conn.setblocking(False)
            except BlockingIOError:
                return []
        try:
            data = self.conn.recv(65536)
        except BlockingIOError:
            return []
        if not data:
            self.conn = None
            return []
        return self.mav.parse_buffer(data) or []


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model")
    parser.add_argument("--sim-port-out", type=int, default=9002)
    parser.add_argument("--defaults")
    parser.add_argument("-O", "--home")
    parser.add_argument("-I", "--instance", type=int, default=0)
    parser.add_argument("--serial0")
    parser.add_argument("-w", "--wipe", action="store_true")
    parser.add_argument("--speedup", type=float, default=1.0)
    args = parser.parse_args()
    child = subprocess.Popen(["sleep", "300"])
    report: dict = {"argv": sys.argv[1:], "pid": os.getpid(), "child": child.pid, "mission": []}
    report_path = os.environ.get("FAKE_ARDUPLANE_REPORT")

    def save() -> None:
        if report_path:
            Path(report_path).write_text(json.dumps(report))

    save()
    gcs = Gcs(5760 + 10 * args.instance)
    peer = ArduPilotPeer(args.sim_port_out)
    mode, armed, expected, reached_at = 0, False, 0, None
    frames, next_beat = 0, 0
    while True:
        peer.step(neutral(), timeout_s=30.0)
        frames += 1
        for message in gcs.poll():
            kind = message.get_type()
            if kind == "MISSION_COUNT":
                expected, report["mission"] = message.count, []
                gcs.mav.mission_request_int_send(255, 0, 0, 0)
            elif kind == "MISSION_ITEM_INT":
                report["mission"].append(
                    [message.seq, message.command, message.x, message.y, message.z]
                )
                if message.seq + 1 < expected:
                    gcs.mav.mission_request_int_send(255, 0, message.seq + 1, 0)
                else:
                    gcs.mav.mission_ack_send(255, 0, 0, 0)
                save()
            elif kind == "COMMAND_LONG":
                if message.command == 176:
                    mode = int(message.param2)
                elif message.command == 400:
                    armed = frames > FAKE_READY_FRAMES and bool(expected)
                    reached_at = frames if armed and mode == AUTO else None
                result = 0 if message.command != 400 or armed else 4
                gcs.mav.command_ack_send(message.command, result)
        if frames >= next_beat:  # 2 Hz of simulated time
            next_beat = frames + 125
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (128 if armed else 0)
            gcs.mav.heartbeat_send(1, 3, base, mode, 4)
            health = mavlink.MAV_SYS_STATUS_PREARM_CHECK if frames > FAKE_READY_FRAMES else 0
            gcs.mav.sys_status_send(0, 0, health, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
            gcs.mav.gps_raw_int_send(0, 3, 0, 0, 0, 0, 0, 0, 0, 10)
        if reached_at is not None and (frames - reached_at) % FAKE_REACH_FRAMES == 0:
            seq = (frames - reached_at) // FAKE_REACH_FRAMES
            if 1 <= seq < expected:
                gcs.mav.mission_item_reached_send(seq)
                gcs.mav.statustext_send(6, f"Reached waypoint #{seq}".encode())


if __name__ == "__main__":
    raise SystemExit(main())
