"""Lockstep steps per second of ``sitl fly --autopilot ardupilot`` over loopback UDP.

The simulator runs as the command a user types (``sitl fly --autopilot ardupilot
--port 0``: physics, sensors, the servo map, the JSON reply); the peer is an instant
ArduPilot: a small C program (compiled into a temporary directory when a C compiler
is found; ``--peer python`` or no compiler: the same peer in Python) that sends a
40-byte servo packet, waits for any reply datagram and sends the next frame at once,
cycling through 64 sets of pulses so that the simulator maps new values every step.
It times the frames after the first seconds (WARM_S: loading or compiling). Prints, median of the
rounds, for each placement (as the OS places the two processes, and both pinned to
one CPU with taskset):

- steps/s and the ratio to the target, 25,000 steps/s (100 x real time at 250 Hz);
- the floor of the same peer against a bare echo (a Python process that answers
  each packet with a fixed reply: no simulation), measured in the same run.

    python benchmarks/bench_ardupilot_link.py [--seconds 10] [--rounds 3] [--peer c|python]
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from rich.console import Console
from rich.table import Table

TARGET_STEPS_PER_S = 25_000.0  # 100 x real time at 250 Hz
WARM_S = 5.0  # untimed first seconds of a simulator round (JIT compile, caches)
ROOT = Path(__file__).resolve().parents[1]
PEER_C = r"""
/* An instant ArduPilot: send servo packet k, wait for any datagram, send k+1. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>
static double now(void) {
  struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec;
}
int main(int argc, char **argv) {
  if (argc != 4) return 2;
  double seconds = atof(argv[2]), warm = atof(argv[3]);
  int s = socket(AF_INET, SOCK_DGRAM, 0);
  struct sockaddr_in a = {0};
  a.sin_family = AF_INET;
  a.sin_port = htons((unsigned short)atoi(argv[1]));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  struct timeval tv = {5, 0};
  setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  unsigned char pkt[40], in[4096];
  uint32_t frame = 0;
  long counted = 0;
  double start = now(), t0 = 0.0, t1 = 0.0;
  for (;;) {
    uint16_t h[20] = {18458, 1200};
    memcpy(&h[2], &frame, 4);
    for (int k = 0; k < 16; k++) h[4 + k] = 0;
    int v = frame % 64;
    h[4] = 1500 + 4 * (v - 32); h[5] = 1550 + 2 * (v - 32); h[6] = 1700; h[7] = 1500;
    memcpy(pkt, h, 40);
    sendto(s, pkt, 40, 0, (struct sockaddr *)&a, sizeof a);
    ssize_t got = recv(s, in, sizeof in, 0);
    if (got <= 0) return 1;
    frame++;
    double t = now() - start;
    if (t >= warm && t0 == 0.0) { t0 = t; counted = 0; }
    if (t0 > 0.0) { counted++; t1 = t; }
    if (t >= warm + seconds) break;
  }
  printf("%ld %.6f\n", counted, t1 - t0);
  return 0;
}
"""
PEER_PY = r"""
import socket, struct, sys, time
port, seconds, warm = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.settimeout(5.0)
fmt = struct.Struct("<HHI16H"); frame = 0; counted = 0; start = time.monotonic(); t0 = t1 = 0.0
while True:
    v = frame % 64
    pwm = [1500 + 4 * (v - 32), 1550 + 2 * (v - 32), 1700, 1500] + [0] * 12
    s.sendto(fmt.pack(18458, 1200, frame, *pwm), ("127.0.0.1", port)); s.recv(4096); frame += 1
    t = time.monotonic() - start
    if t >= warm and t0 == 0.0: t0 = t; counted = 0
    if t0 > 0.0: counted += 1; t1 = t
    if t >= warm + seconds: break
print(counted, t1 - t0)
"""
ECHO_PY = r"""
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
reply = b'\n{"timestamp":0.004,"imu":{"gyro":[0,0,0],"accel_body":[0,0,-9.8]}}\n'
buf = bytearray(2048)
while True:
    n, addr = s.recvfrom_into(buf); s.sendto(reply, addr)
"""


def peer_command(kind: str, directory: Path) -> tuple[list[str], str]:
    """The peer's command (PORT and SECONDS appended) and which peer it is."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if kind == "c" and compiler:
        source, binary = directory / "peer.c", directory / "peer"
        source.write_text(PEER_C)
        done = subprocess.run(
            [compiler, "-O2", "-o", str(binary), str(source)], capture_output=True
        )
        if done.returncode == 0:
            return [str(binary)], "C"
    script = directory / "peer.py"
    script.write_text(PEER_PY)
    return [sys.executable, str(script)], "Python"


def pinned(command: list[str], one_cpu: bool) -> list[str]:
    """``command`` on CPU 0 only (taskset) when ``one_cpu``."""
    return ["taskset", "-c", "0", *command] if one_cpu else command


def run_peer(peer: list[str], port: int, seconds: float, one_cpu: bool, warm_s: float) -> float:
    """Steps per second the peer measured against ``port`` after ``warm_s`` [s] untimed."""
    done = subprocess.run(
        pinned([*peer, str(port), str(seconds), str(warm_s)], one_cpu),
        capture_output=True,
        text=True,
        timeout=seconds + 120,
    )
    if done.returncode != 0:
        raise RuntimeError(f"peer failed: {done.stdout}{done.stderr}")
    counted, elapsed = done.stdout.split()
    return int(counted) / float(elapsed)


def simulator_round(peer: list[str], seconds: float, one_cpu: bool) -> float:
    """One round against ``sitl fly --autopilot ardupilot``: steps/s."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    sim = subprocess.Popen(
        pinned(
            [sys.executable, "-m", "bridge.cli", "fly", "--autopilot", "ardupilot", "--port", "0"],
            one_cpu,
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=ROOT,
    )
    try:
        assert sim.stdout is not None
        match = re.search(r"UDP 127\.0\.0\.1:(\d+)", sim.stdout.readline())
        if not match:
            raise RuntimeError("the simulator did not start")
        # the first seconds (the kernels loading or compiling) are not timed
        return run_peer(peer, int(match.group(1)), seconds, one_cpu, WARM_S)
    finally:
        sim.terminate()
        sim.communicate(timeout=30)


def echo_round(peer: list[str], directory: Path, seconds: float, one_cpu: bool) -> float:
    """One round against a bare Python echo: the floor of the exchange."""
    script = directory / "echo.py"
    script.write_text(ECHO_PY)
    echo = subprocess.Popen(
        pinned([sys.executable, str(script)], one_cpu), stdout=subprocess.PIPE, text=True
    )
    try:
        assert echo.stdout is not None
        port = int(echo.stdout.readline())
        return run_peer(peer, port, seconds, one_cpu, 1.0)
    finally:
        echo.kill()
        echo.communicate()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--peer", choices=("c", "python"), default="c")
    args = parser.parse_args()
    console = Console()
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        peer, kind = peer_command(args.peer, directory)
        table = Table(title=f"ArduPilot JSON lockstep, {kind} peer, {args.rounds} rounds")
        for column in ("placement", "steps/s (median)", "best", "x target", "bare echo"):
            table.add_column(column, justify="right")
        for one_cpu in (False, True):
            if one_cpu and not shutil.which("taskset"):
                continue
            sims, echoes = [], []
            for _ in range(args.rounds):
                sims.append(simulator_round(peer, args.seconds, one_cpu))
                echoes.append(echo_round(peer, directory, args.seconds, one_cpu))
            median = statistics.median(sims)
            table.add_row(
                "one CPU" if one_cpu else "as placed",
                f"{median:,.0f}",
                f"{max(sims):,.0f}",
                f"{median / TARGET_STEPS_PER_S:.2f}",
                f"{statistics.median(echoes):,.0f}",
            )
        console.print(table)


if __name__ == "__main__":
    main()
