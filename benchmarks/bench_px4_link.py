"""Lockstep steps per second of ``sitl fly --autopilot px4`` over loopback TCP.

The simulator runs in this process (under cProfile when --profile); the peer is a
subprocess that answers every HIL_SENSOR at once with a pre-encoded
HIL_ACTUATOR_CONTROLS (armed, lockstep), framing the byte stream by hand so the
peer costs as little as possible. Prints steps/s and the ratio to 25,000 steps/s
(100x real time at 250 Hz), then (--profile) where the time goes.

    python benchmarks/bench_px4_link.py [--seconds 20] [--rounds 3] [--profile]

Also measured in the same run: the simulator's own CPU time per step, and the
link's floor, a bare exchange of one HIL_SENSOR frame and its answer with the same
peer (kernel, process wake-ups and the peer's parsing: no simulation).
"""

import argparse
import cProfile
import io
import os
import pstats
import socket
import statistics
import subprocess
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink
from rich.console import Console
from rich.table import Table

from bridge.hil_messages import SensorLatch, hil_sensor, hil_state_quaternion
from bridge.px4_run import FlyRequest, build_world, fly
from sitl.aircraft import load_aircraft
from sitl.simulation import SITL_DT_S

TARGET_STEPS_PER_S = 25_000.0  # 100 x real time at 250 Hz
HIL_SENSOR_ID = 107


def peer(port: int) -> None:
    """Answer every HIL_SENSOR at once until the simulator closes."""

    class Out:
        def write(self, data: bytes) -> None:
            sock.sendall(data)

    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    mav = mavlink.MAVLink(Out(), 1, 1)
    mav.heartbeat_send(1, 12, 0, 0, 3)
    mav.command_long_send(0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0)
    controls = [0.0] * 16
    controls[4] = 0.0
    answer = mav.hil_actuator_controls_encode(0, controls, 128, 1).pack(mav)
    buffer = b""
    while True:
        data = sock.recv(65536)
        if not data:
            return
        buffer += data
        n_sensor = 0
        k = 0
        while len(buffer) - k >= 12:
            if buffer[k] != 0xFD:
                k += 1
                continue
            length = buffer[k + 1]
            size = 12 + length + (13 if buffer[k + 2] & 1 else 0)
            if len(buffer) - k < size:
                break
            msgid = buffer[k + 7] | buffer[k + 8] << 8 | buffer[k + 9] << 16
            if msgid == HIL_SENSOR_ID:
                n_sensor += 1
            k += size
        buffer = buffer[k:]
        if n_sensor:
            sock.sendall(answer * n_sensor)


class _StartPeer(io.TextIOBase):
    """The runner's output: starts the peer once the port is printed."""

    def __init__(self) -> None:
        self.peer: subprocess.Popen[bytes] | None = None
        self.lines: list[str] = []
        self.connected_at = 0.0  # perf_counter when PX4 connected: the loop starts
        self.connected_cpu = 0.0  # process_time then

    def write(self, text: str) -> int:
        self.lines.append(text)
        if "PX4 connected" in text:
            self.connected_at = time.perf_counter()
            self.connected_cpu = time.process_time()
        if self.peer is None and "listening for PX4 on" in text:
            port = text.strip().rsplit(":", 1)[1]
            self.peer = subprocess.Popen([sys.executable, __file__, "--peer", port])
        return len(text)


def warm_up(request: FlyRequest) -> None:
    """Compile (or load) every kernel the loop calls, so that no compilation is timed.

    The kernel cache is keyed by a hash of sitl's sources: after any edit the first
    run compiles for seconds.
    """
    world, controls = build_world(request)
    latch = SensorLatch()
    for _ in range(300):
        latch.update(world.step(controls))
        hil_sensor(world.time_s, latch)
        hil_state_quaternion(world.simulation.truth())


def round_trip_floor_us(exchanges: int) -> float:
    """Microseconds per lockstep exchange with no simulation: the link's floor.

    One pre-encoded HIL_SENSOR out, the peer's HIL_ACTUATOR_CONTROLS back, over the
    same loopback TCP with the same peer (a subprocess): what the kernel, the two
    processes' wake-ups and the peer's parsing cost per step.
    """
    mav = mavlink.MAVLink(None, 1, 51)
    frame = mav.hil_sensor_encode(0, *([0.0] * 13), 0x1FFF, 0).pack(mav)
    server = socket.create_server(("127.0.0.1", 0))
    child = subprocess.Popen([sys.executable, __file__, "--peer", str(server.getsockname()[1])])
    conn, _ = server.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    conn.recv(4096)  # its heartbeat and command
    answer_bytes = 12 + 81  # an unsigned HIL_ACTUATOR_CONTROLS frame at most
    for _ in range(200):  # both processes awake
        conn.sendall(frame)
        conn.recv(answer_bytes)
    start = time.perf_counter()
    for _ in range(exchanges):
        conn.sendall(frame)
        conn.recv(answer_bytes)
    elapsed = time.perf_counter() - start
    conn.close()
    server.close()
    child.wait(timeout=30)
    return elapsed / exchanges * 1e6


def one_run(request: FlyRequest, profiler: cProfile.Profile | None) -> tuple[float, float, str]:
    """(wall [s], CPU of this process [s]) of one lockstep session, and its stats line."""
    out = _StartPeer()
    if profiler is not None:
        profiler.enable()
    fly(request, out)
    if profiler is not None:
        profiler.disable()
    wall = time.perf_counter() - out.connected_at  # the loop only: no build, trim, peer start
    cpu = time.process_time() - out.connected_cpu
    if out.peer is not None:
        out.peer.wait(timeout=30)
    stats_line = next(x for x in out.lines if "stats" in x).strip()
    return wall, cpu, stats_line


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--peer", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.peer is not None:
        peer(args.peer)
        return
    request = FlyRequest(
        aircraft=load_aircraft("c172"),
        port=0,
        speed=float("inf"),
        duration_s=args.seconds,
        air_start=True,
        lockstep_timeout_s=1.0,
    )
    console = Console()
    warm_up(request)
    steps = round(args.seconds / SITL_DT_S)
    walls, cpus, floors = [], [], []
    stats_line = ""
    for _ in range(args.rounds):
        wall, cpu, stats_line = one_run(request, None)
        walls.append(wall)
        cpus.append(cpu)
        floors.append(round_trip_floor_us(steps))
    wall, cpu, floor = (statistics.median(v) for v in (walls, cpus, floors))
    rate = steps / wall
    table = Table(
        title=f"PX4 lockstep over loopback TCP: {steps} steps, median of {args.rounds} rounds"
    )
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("steps/s", f"{rate:,.0f}")
    table.add_row("x real time (250 Hz)", f"{rate * SITL_DT_S:.1f}x")
    table.add_row("of the 25,000 steps/s target", f"{rate / TARGET_STEPS_PER_S:.2f}")
    table.add_row("wall per step", f"{wall / steps * 1e6:.1f} us")
    table.add_row("  simulator CPU per step", f"{cpu / steps * 1e6:.1f} us")
    table.add_row("  link floor (exchange, no simulation)", f"{floor:.1f} us")
    table.add_row("rounds (steps/s)", ", ".join(f"{steps / w:,.0f}" for w in walls))
    console.print(table)
    console.print(stats_line)
    if args.profile:
        profiler = cProfile.Profile()
        one_run(request, profiler)
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(20)
        console.print("[bold]where the time goes (one more run, under cProfile: slower)[/bold]")
        print(text.getvalue())


if __name__ == "__main__":
    main()
