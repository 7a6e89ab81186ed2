"""Lockstep steps per second of ``sitl fly --autopilot px4`` over loopback TCP.

The simulator runs in a child process (the loop exactly as ``sitl fly`` runs it:
physics, sensors, HIL encoding, decoding, the channel map); the peer is another
process that answers every HIL_SENSOR at once with a pre-encoded
HIL_ACTUATOR_CONTROLS (armed, lockstep), cycling through 64 different sets of
outputs so that the simulator decodes and maps new values every step. The peer is
as cheap as possible, since it is part of every round trip: a small C program
(compiled into a temporary directory when a C compiler is found; ``--peer python``
or no compiler: the same peer in Python). Prints, median of the rounds:

- steps/s and the ratio to 25,000 steps/s (100x real time at 250 Hz);
- the simulator's CPU time per step (its process only);
- floors with the same peer: a bare exchange (one step's HIL_SENSOR and
  HIL_STATE_QUATERNION frames out, the answer back, no simulation), World.step
  alone, and World.step plus the bare exchange (the loop with bridge code that
  costs nothing: what no bridge can beat with this World.step);
- the loop with World.step replayed from a recording (physics and sensors for
  free: everything else of the step), and so what World.step may cost for the
  target;
- with ``--profile``, where the time goes (cProfile of one more run).

On a shared machine the rounds scatter widely: compare medians measured in the
same run, and the best round (the least disturbed). Each round runs twice by
default (``--placement``): as the OS places the two processes, and with both pinned
to one CPU. On the project's virtual machines a wake-up across CPUs costs some
30 us each way when the other CPU is idle (a bare loopback TCP ping-pong: 62 us
wall across CPUs, 6 us on one), which bounds the first at about 8,000 steps/s
whatever the simulator does; on one CPU the peer's time adds to ours instead.

``--baseline TREE`` measures another source tree (e.g. ``mkdir /tmp/old && git
archive HEAD~1 | tar -x -C /tmp/old``) the same way, round for round alternately,
and prints both and their ratio.

    python benchmarks/bench_px4_link.py [--seconds 20] [--rounds 3] [--profile]
                                        [--peer c|python] [--baseline TREE]
"""

import argparse
import cProfile
import io
import json
import math
import os
import pstats
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink
from rich.console import Console
from rich.table import Table

if TYPE_CHECKING:
    from bridge.px4.run import FlyRequest

TARGET_STEPS_PER_S = 25_000.0  # 100 x real time at 250 Hz
SITL_DT_S = 0.004  # the lockstep step (sitl.sim.simulation.SITL_DT_S)
HIL_SENSOR_ID = 107
PX4_SYSTEM_ID, PX4_COMPONENT_ID = 1, 1
ANSWERS = 64  # different HIL_ACTUATOR_CONTROLS the peer cycles through
ANSWER_BYTES = 93  # an unstripped HIL_ACTUATOR_CONTROLS frame (mode != 0)
FLOOR_EXCHANGES = 5000
PEER_C = r"""
/* Answer every HIL_SENSOR (107) with the next of N pre-encoded frames of SIZE bytes. */
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>
int main(int argc, char **argv) {
  if (argc != 5) return 2;
  int size = atoi(argv[3]);
  static unsigned char answers[1 << 16], hello[1024], in[1 << 16], out[1 << 16];
  FILE *f = fopen(argv[2], "rb");
  if (!f) return 2;
  int n = (int)fread(answers, 1, sizeof answers, f) / size;
  fclose(f);
  f = fopen(argv[4], "rb");
  if (!f) return 2;
  size_t hello_n = fread(hello, 1, sizeof hello, f);
  fclose(f);
  int s = socket(AF_INET, SOCK_STREAM, 0), one = 1;
  struct sockaddr_in a = {0};
  a.sin_family = AF_INET;
  a.sin_port = htons((unsigned short)atoi(argv[1]));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(s, (struct sockaddr *)&a, sizeof a) != 0) return 1;
  setsockopt(s, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  send(s, hello, hello_n, 0);
  size_t have = 0;
  int next = 0;
  for (;;) {
    ssize_t got = recv(s, in + have, sizeof in - have, 0);
    if (got <= 0) return 0;
    have += (size_t)got;
    size_t k = 0, o = 0;
    while (have - k >= 12) {
      if (in[k] != 0xFD) { k++; continue; }
      size_t frame = 12 + in[k + 1] + ((in[k + 2] & 1) ? 13 : 0);
      if (have - k < frame) break;
      if ((in[k + 7] | in[k + 8] << 8 | in[k + 9] << 16) == 107 && o + size <= sizeof out) {
        memcpy(out + o, answers + (size_t)next * size, size);
        o += size;
        next = (next + 1) % n;
      }
      k += frame;
    }
    memmove(in, in + k, have - k);
    have -= k;
    if (o && send(s, out, o, 0) < 0) return 0;
  }
}
"""


def peer_files(directory: Path) -> tuple[Path, Path]:
    """(answers, hello): ANSWERS pre-encoded answers and PX4's HEARTBEAT + interval request."""
    mav = mavlink.MAVLink(None, PX4_SYSTEM_ID, PX4_COMPONENT_ID)
    frames = []
    for k in range(ANSWERS):
        outputs = [0.0] * 16  # airframe 1030: rudder 2, throttle 4, ailerons 5/6, elevator 7
        phase = 2.0 * math.pi * k / ANSWERS
        roll, pitch = 0.02 * math.sin(phase), 0.05 + 0.02 * math.cos(phase)
        outputs[2], outputs[4], outputs[5], outputs[6], outputs[7] = 0.0, 0.7, -roll, roll, pitch
        mode = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | 1
        frames.append(mav.hil_actuator_controls_encode(0, outputs, mode, 1).pack(mav))
    assert {len(f) for f in frames} == {ANSWER_BYTES}
    hello = mav.heartbeat_encode(1, 12, 0, 0, 3).pack(mav)
    hello += mav.command_long_encode(
        0, 0, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
        mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 5000, 0, 0, 0, 0, 0,
    ).pack(mav)  # fmt: skip
    (directory / "answers.bin").write_bytes(b"".join(frames))
    (directory / "hello.bin").write_bytes(hello)
    return directory / "answers.bin", directory / "hello.bin"


def peer_command(kind: str, directory: Path) -> tuple[list[str], str]:
    """The peer's command line (PORT stands for the port) and which peer it is."""
    answers, hello = peer_files(directory)
    compiler = shutil.which("cc") or shutil.which("gcc")
    if kind == "c" and compiler is not None:
        source, binary = directory / "peer.c", directory / "peer"
        source.write_text(PEER_C)
        subprocess.run([compiler, "-O2", "-o", str(binary), str(source)], check=True)
        return [str(binary), "PORT", str(answers), str(ANSWER_BYTES), str(hello)], "C"
    command = [sys.executable, __file__, "--serve-peer", "PORT", str(answers), str(hello)]
    return command, "Python"


def python_peer(port: int, answers_path: str, hello_path: str) -> None:
    """The C peer in Python: answer every HIL_SENSOR at once until the simulator closes."""
    data = Path(answers_path).read_bytes()
    answers = [data[k : k + ANSWER_BYTES] for k in range(0, len(data), ANSWER_BYTES)]
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sock.sendall(Path(hello_path).read_bytes())
    buffer = b""
    next_answer = 0
    while True:
        try:
            received = sock.recv(65536)
        except ConnectionError:
            return
        if not received:
            return
        buffer += received
        out = []
        k = 0
        while len(buffer) - k >= 12:
            if buffer[k] != 0xFD:
                k += 1
                continue
            size = 12 + buffer[k + 1] + (13 if buffer[k + 2] & 1 else 0)
            if len(buffer) - k < size:
                break
            if buffer[k + 7] | buffer[k + 8] << 8 | buffer[k + 9] << 16 == HIL_SENSOR_ID:
                out.append(answers[next_answer])
                next_answer = (next_answer + 1) % len(answers)
            k += size
        buffer = buffer[k:]
        if out:
            try:
                sock.sendall(b"".join(out))
            except ConnectionError:
                return


def _start(peer: list[str], port: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen([str(port) if a == "PORT" else a for a in peer])


# -- measurements (run in a child process: ``--measure``) --------------------------------


class _StartPeer(io.TextIOBase):
    """The runner's output: starts the peer once the port is printed."""

    def __init__(self, peer: list[str]) -> None:
        self.command = peer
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
            self.peer = _start(self.command, int(text.strip().rsplit(":", 1)[1]))
        return len(text)


def _request(seconds: float) -> "FlyRequest":  # (imported from the tree measured)
    from bridge.px4.run import FlyRequest
    from sitl.profile.aircraft import load_aircraft

    return FlyRequest(
        aircraft=load_aircraft("c172"),
        port=0,
        speed=float("inf"),
        duration_s=seconds,
        air_start=True,
        lockstep_timeout_s=1.0,
    )


def one_run(seconds: float, peer: list[str], profiler: cProfile.Profile | None) -> dict:
    """Wall and CPU time per step of one lockstep session of ``seconds`` simulated."""
    from bridge.px4.run import fly

    out = _StartPeer(peer)
    if profiler is not None:
        profiler.enable()
    fly(_request(seconds), out)
    if profiler is not None:
        profiler.disable()
    wall = time.perf_counter() - out.connected_at  # the loop only: no build, trim, peer start
    cpu = time.process_time() - out.connected_cpu
    if out.peer is not None:
        out.peer.wait(timeout=30)
    steps = round(seconds / SITL_DT_S)
    stats_line = next(x for x in out.lines if "stats" in x).strip()
    return {"wall_us": wall / steps * 1e6, "cpu_us": cpu / steps * 1e6, "stats": stats_line}


class _ReplayedSimulation:
    """The simulation's face the loop uses (time_s, truth()), from recorded steps."""

    def __init__(self) -> None:
        self.time_s = 0.0
        self.current: object = None

    def truth(self) -> object:
        return self.current


class ReplayedWorld:
    """A World whose step costs nothing: it hands out the steps a real one recorded.

    Run through the lockstep loop (bridge.px4.run._loop) it measures everything but
    the physics and the sensors: what is left of the step for World.step.
    """

    def __init__(self, seconds: float) -> None:
        from bridge.px4.run import build_world

        world, controls = build_world(_request(seconds))
        self.config = world.config
        self.steps = []
        for _ in range(round(seconds / SITL_DT_S) + 1):
            readings = world.step(controls)
            self.steps.append((world.time_s, readings, world.simulation.truth()))
        self.simulation = _ReplayedSimulation()
        self._next = 0

    @property
    def time_s(self) -> float:
        return self.simulation.time_s

    def step(self, controls: object) -> list:
        time_s, readings, truth = self.steps[self._next]
        self._next += 1
        self.simulation.time_s, self.simulation.current = time_s, truth
        return readings


def replayed_run(seconds: float, peer: list[str]) -> tuple[float, float]:
    """(wall, CPU) [us] per step of the lockstep loop with World.step replayed."""
    from bridge.px4.link import Px4Link
    from bridge.px4.run import _loop
    from sitl.model.state import Controls

    world = ReplayedWorld(seconds)
    request = _request(seconds)
    link = Px4Link("127.0.0.1", 0)
    child = _start(peer, link.port)
    link.accept()
    wall, cpu = time.perf_counter(), time.process_time()
    _loop(request, world, link, Controls(), io.StringIO())  # type: ignore[arg-type]
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    link.close()
    child.wait(timeout=30)
    steps = round(seconds / SITL_DT_S)
    return wall / steps * 1e6, cpu / steps * 1e6


def step_frames() -> bytes:
    """One step's frames as the simulator sends them: HIL_SENSOR and HIL_STATE_QUATERNION."""
    mav = mavlink.MAVLink(None, 1, 51)
    sensor = mav.hil_sensor_encode(4000, *([0.1] * 13), 0x1FFF, 0).pack(mav)
    state = mav.hil_state_quaternion_encode(
        4000, [1.0, 0.0, 0.0, 0.0], 0.1, 0.1, 0.1, 351452000, -1067953000, 2079000,
        2000, 3000, 10, 4400, 4500, 0, 0, -1000,
    ).pack(mav)  # fmt: skip
    return sensor + state


def floors(peer: list[str], exchanges: int) -> dict:
    """Per step: bare exchange (wall, CPU), World.step alone (CPU), World.step + exchange."""
    from bridge.px4.run import build_world

    world, controls = build_world(_request(1.0))
    for _ in range(300):
        world.step(controls)
    start = time.process_time()
    for _ in range(exchanges):
        world.step(controls)
    world_cpu = (time.process_time() - start) / exchanges

    frames = step_frames()
    server = socket.create_server(("127.0.0.1", 0))
    child = _start(peer, server.getsockname()[1])
    conn, _ = server.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    conn.recv(4096)  # its heartbeat and command
    buffer = bytearray(65536)

    def exchange(n: int, physics: bool) -> tuple[float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(n):
            if physics:
                world.step(controls)
            conn.sendall(frames)
            got = 0
            while got < ANSWER_BYTES:
                got += conn.recv_into(memoryview(buffer)[got:])
        return (time.perf_counter() - wall) / n, (time.process_time() - cpu) / n

    exchange(200, False)  # both processes awake
    bare_wall, bare_cpu = exchange(exchanges, False)
    both_wall, both_cpu = exchange(exchanges, True)
    conn.close()
    server.close()
    child.wait(timeout=30)
    return {
        "bare_wall_us": bare_wall * 1e6,
        "bare_cpu_us": bare_cpu * 1e6,
        "world_cpu_us": world_cpu * 1e6,
        "world_exchange_wall_us": both_wall * 1e6,
        "world_exchange_cpu_us": both_cpu * 1e6,
    }


def warm_up() -> None:
    """Compile (or load) every kernel the loop calls, so that no compilation is timed."""
    from bridge.px4.run import build_world

    world, controls = build_world(_request(1.0))
    for _ in range(300):
        world.step(controls)


def measure(seconds: float, peer: list[str]) -> None:
    """One round in this process (the tree on sys.path): a JSON line on stdout."""
    warm_up()
    result = one_run(seconds, peer, None)
    result.update(floors(peer, FLOOR_EXCHANGES))
    try:
        result["replayed_wall_us"], result["replayed_cpu_us"] = replayed_run(seconds, peer)
    except (ImportError, TypeError, AttributeError):  # (a tree whose loop differs)
        result["replayed_wall_us"] = result["replayed_cpu_us"] = math.nan
    print(json.dumps(result), flush=True)


def _pin_to(cpu: int | None) -> Callable[[], None] | None:
    """A pre-exec hook pinning the round (and the peer it starts) to ``cpu`` (None: not)."""
    if cpu is None:
        return None
    return lambda: os.sched_setaffinity(0, {cpu})


def _round(tree: str, seconds: float, peer: list[str], cpu: int | None) -> dict:
    env = dict(os.environ, PYTHONPATH=tree)
    command = [sys.executable, __file__, "--measure", str(seconds), "--peer-command", *peer]
    done = subprocess.run(
        command, env=env, capture_output=True, text=True, check=False, preexec_fn=_pin_to(cpu)
    )
    if done.returncode != 0:
        raise RuntimeError(f"{tree}: {done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _table(console: Console, title: str, rounds: list[dict], steps: int, peer: str) -> None:
    def median(key: str) -> float:
        return statistics.median(r[key] for r in rounds)

    rate = 1e6 / median("wall_us")
    table = Table(title=f"{title}: {steps} steps, median of {len(rounds)} rounds, {peer} peer")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_row("steps/s", f"{rate:,.0f}")
    table.add_row("x real time (250 Hz)", f"{rate * SITL_DT_S:.1f}x")
    table.add_row("of the 25,000 steps/s target", f"{rate / TARGET_STEPS_PER_S:.2f}")
    table.add_row("wall per step", f"{median('wall_us'):.1f} us")
    table.add_row("  simulator CPU per step", f"{median('cpu_us'):.1f} us")
    table.add_row(
        "floor: bare exchange (wall / CPU)",
        f"{median('bare_wall_us'):.1f} / {median('bare_cpu_us'):.1f} us",
    )
    table.add_row("floor: World.step alone (CPU)", f"{median('world_cpu_us'):.1f} us")
    table.add_row(
        "floor: World.step + exchange (wall / CPU)",
        f"{median('world_exchange_wall_us'):.1f} / {median('world_exchange_cpu_us'):.1f} us",
    )
    table.add_row(
        "the loop, World.step replayed (wall / CPU)",
        f"{median('replayed_wall_us'):.1f} / {median('replayed_cpu_us'):.1f} us",
    )
    budget = 1e6 / TARGET_STEPS_PER_S - median("replayed_wall_us")
    table.add_row("  so World.step may cost (wall, for the target)", f"{budget:.1f} us")
    best = min(r["wall_us"] for r in rounds)  # (the least disturbed by other processes)
    table.add_row("best round: steps/s (wall per step)", f"{1e6 / best:,.0f} ({best:.1f} us)")
    table.add_row("rounds (steps/s)", ", ".join(f"{1e6 / r['wall_us']:,.0f}" for r in rounds))
    console.print(table)
    console.print(rounds[-1]["stats"])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--peer", choices=("c", "python"), default="c")
    parser.add_argument("--baseline", help="another source tree, measured alternately")
    parser.add_argument(
        "--placement",
        choices=("both", "os", "one-core"),
        default="both",
        help="where the simulator and the peer run: as the OS places them, pinned to one"
        " CPU together, or both in turn (default)",
    )
    parser.add_argument("--serve-peer", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--measure", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--peer-command", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve_peer is not None:
        port, answers, hello = args.serve_peer
        python_peer(int(port), answers, hello)
        return
    if args.measure is not None:
        measure(args.measure, args.peer_command)
        return
    console = Console()
    here = str(Path(__file__).resolve().parents[1])
    trees = {"this tree": here}
    if args.baseline:
        trees = {"baseline": str(Path(args.baseline).resolve()), **trees}
    first_cpu = min(os.sched_getaffinity(0))
    placements: dict[str, int | None] = {}
    if args.placement in ("both", "os"):
        placements["as the OS places them"] = None
    if args.placement in ("both", "one-core"):
        placements[f"simulator and peer on CPU {first_cpu}"] = first_cpu
    steps = round(args.seconds / SITL_DT_S)
    with tempfile.TemporaryDirectory() as directory:
        peer, peer_kind = peer_command(args.peer, Path(directory))
        runs = [(tree, placement) for tree in trees for placement in placements]
        results: dict[tuple[str, str], list[dict]] = {run: [] for run in runs}
        for k in range(args.rounds):
            for name, placement in runs:
                console.print(f"round {k + 1}/{args.rounds}: {name}, {placement}", style="dim")
                cpu = placements[placement]
                results[name, placement].append(_round(trees[name], args.seconds, peer, cpu))
        for name, placement in runs:
            title = f"PX4 lockstep over loopback TCP, {name}, {placement}"
            _table(console, title, results[name, placement], steps, peer_kind)
        if args.baseline:
            placement = next(iter(placements))
            ratio = results["baseline", placement], results["this tree", placement]
            walls = [statistics.median(r["wall_us"] for r in x) for x in ratio]
            cpus = [statistics.median(r["cpu_us"] for r in x) for x in ratio]
            console.print(
                f"this tree / baseline: {walls[0] / walls[1]:.2f}x the steps/s, "
                f"{cpus[1] / cpus[0]:.2f}x the CPU per step"
            )
        if args.profile:
            sys.path.insert(0, here)
            warm_up()
            profiler = cProfile.Profile()
            one_run(args.seconds, peer, profiler)
            text = io.StringIO()
            pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(25)
            console.print("[bold]where the time goes (one more run, under cProfile: slower)[/bold]")
            print(text.getvalue())


if __name__ == "__main__":
    main()
