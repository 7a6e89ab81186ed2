"""The cost of ``--web`` with one browser watching: the main job and the PX4 lockstep.

Both measured in this process, round by round alternately with and without the page
(the machines are shared and noisy: only ratios measured together mean anything):

- the main job: the README's ``sitl fly --mission missions/book-scenario.plan --speed
  max`` (bridge.run.builtin.run, ``--no-mavlink``), its speed-up (simulated over wall
  seconds) and CPU time, with a WebService on a WebServer that a headless chromium
  (Debian's, tests/support/web_page.py's flags) has open, and with one that only a
  WebSocket client in another process reads (a browser on another machine), against
  none;
- the lockstep: ``sitl fly --autopilot px4 --speed max`` against bench_px4_link.py's
  peer (C when a compiler is found), wall and CPU time per step from PX4's connection
  to the end, with ``--web`` and the page open (the peer starts once the page is
  live), against none. The simulator, its server thread and the peer share one CPU
  (``--unpinned``: not); chromium runs on the other CPUs (``--browser-anywhere``:
  wherever the OS places it, the simulator's CPU included).

The control: the main job beside a process that spins 30% of the time and no page
(what any such neighbour costs on this machine). The server's thread and the frames'
JSON are in this process's CPU time; chromium's
rendering runs in its own processes, on the same machine (measured here: some 30% of
a core at 20 frames/s with SwiftShader's software WebGL, half of it the 3D view). Target: each ratio
within 5% (``TARGET_RATIO``, issue 16). The flights must be the same (a page never
changes a flight): the main job's summaries are compared.

    python benchmarks/bench_web.py [--rounds 3] [--seconds 120] [--unpinned]
"""

import argparse
import io
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests" / "support"), str(ROOT / "benchmarks")]

from bench_px4_link import SITL_DT_S, _request, _start, peer_command, warm_up  # noqa: E402
from web_page import PageErrors, open_browser  # noqa: E402

from bridge.run.builtin import BuiltinRequest, load_plan, run  # noqa: E402
from bridge.run.service import Service  # noqa: E402
from bridge.web.server import WebServer  # noqa: E402
from bridge.web.service import WebService, hello  # noqa: E402
from sitl.autopilot.flight.loop import FlightLoop  # noqa: E402
from sitl.profile.aircraft import load_aircraft  # noqa: E402

MISSION = ROOT / "missions" / "book-scenario.plan"
# A page elsewhere (another machine's browser costs this one only the WebSocket): a
# client process that reads every message until the server closes.
# The control: a process that spins 30% of the time (chromium's share rendering the
# page here), to tell what any such neighbour costs from what the page's code does.
SPINNER = """
import time
while True:
    t = time.monotonic()
    while time.monotonic() - t < 0.015:
        pass
    time.sleep(0.035)
"""
SOCKET_CLIENT = """
import asyncio, sys, aiohttp
async def main():
    async with aiohttp.ClientSession() as s, s.ws_connect(sys.argv[1] + "ws") as ws:
        print("connected", flush=True)
        async for _ in ws:
            pass
asyncio.run(main())
"""
TARGET_RATIO = 0.95  # of the speed without the page
CHROMIUM_DIR = "/usr/lib/chromium/"  # Debian's chromium: /usr/bin/chromium runs from here
TIMING = frozenset({"wall_time_s", "cpu_time_s", "speedup"})


def pin_browser(cpus: set[int]) -> None:
    """Every thread of every chromium process onto ``cpus``.

    Started with them, chromium inherits them, but its software WebGL (SwiftShader's
    marl scheduler) pins one worker thread to each CPU of the machine itself, the
    simulator's included: those threads are moved after each page load.
    """
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if not os.readlink(f"/proc/{pid}/exe").startswith(CHROMIUM_DIR):
                continue
            for tid in os.listdir(f"/proc/{pid}/task"):
                os.sched_setaffinity(int(tid), cpus)
        except OSError:  # (gone meanwhile, or not ours)
            continue


class SharedWebService(WebService):
    """A WebService whose server outlives the flight (the page stays open across rounds)."""

    def close(self) -> None:
        """Leave the server running."""


def main_job(server: WebServer | None) -> dict:
    """One main-job flight (with a page on ``server``, or none): its summary."""
    request = BuiltinRequest(
        aircraft=load_aircraft("c172"), mission=load_plan(str(MISSION)), speed=math.inf
    )

    def services(loop: FlightLoop) -> list[Service]:
        return [SharedWebService(server, loop, loop.world.config.aircraft)] if server else []

    return run(request, services, out=io.StringIO()).to_json()


class PeerStarter(io.TextIOBase):
    """The PX4 runner's output: opens the page (when asked) and then starts the peer."""

    def __init__(self, peer: list[str], page: Any, pin: Callable[[], None] | None) -> None:
        self.peer_command, self.page, self.pin = peer, page, pin
        self.port: int | None = None
        self.peer = None
        self.connected_at = self.connected_cpu = 0.0

    def write(self, text: str) -> int:
        if "listening for PX4 on" in text:
            self.port = int(text.strip().rsplit(":", 1)[1])
            if self.page is None:
                self.peer = _start(self.peer_command, self.port)
        if "web page at" in text and self.page is not None:
            url = text.split("web page at ", 1)[1].split()[0]
            self.page.goto(url)
            self.page.wait_for_selector('#status[data-status="live"]', timeout=30_000)
            if self.pin is not None:
                self.pin()
            assert self.port is not None
            self.peer = _start(self.peer_command, self.port)
        if "PX4 connected" in text:
            self.connected_at, self.connected_cpu = time.perf_counter(), time.process_time()
        return len(text)


def lockstep(
    seconds: float, peer: list[str], page: Any, pin: Callable[[], None] | None = None
) -> tuple[float, float]:
    """Wall and CPU [us] per lockstep step (with ``--web`` and ``page`` watching, or none)."""
    from bridge.px4.run import fly

    views = argparse.Namespace(web="127.0.0.1:0", web_controls=False, flightgear=None)
    request = replace(_request(seconds), views_args=views if page is not None else None)
    out = PeerStarter(peer, page, pin)
    fly(request, out)
    wall, cpu = time.perf_counter() - out.connected_at, time.process_time() - out.connected_cpu
    if out.peer is not None:
        out.peer.wait(timeout=30)
    steps = round(seconds / SITL_DT_S)
    return wall / steps * 1e6, cpu / steps * 1e6


def main() -> None:
    """Run the rounds and print the ratios."""
    from playwright.sync_api import sync_playwright

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=120.0, help="lockstep: simulated s")
    parser.add_argument(
        "--unpinned",
        action="store_true",
        help="leave the simulator (and the peer) where the OS places them; by default both"
        " share one CPU, as bench_px4_link.py's one-core placement: across CPUs an idle"
        " CPU's wake-up dominates the lockstep, and a busy browser would seem to speed it up",
    )
    parser.add_argument(
        "--browser-anywhere",
        action="store_true",
        help="leave chromium where the OS places it; by default it runs on the CPUs the"
        " simulator does not (a browser on the same machine, on its own core: what a"
        " browser elsewhere is to the simulator, less the network)",
    )
    args = parser.parse_args()
    cpus = sorted(os.sched_getaffinity(0))
    sim_cpu, browser_cpus = {cpus[0]}, set(cpus[1:]) or {cpus[0]}
    warm_up()
    main_job(None)  # (the kernels compiled or loaded)
    if not args.browser_anywhere:  # (Playwright's driver and its chromium inherit it)
        os.sched_setaffinity(0, browser_cpus)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as playwright:
        peer, peer_kind = peer_command("c", Path(tmp))
        browser = open_browser(playwright, Path(tmp) / "profile")
        page = browser.new_page()
        errors = PageErrors(page)
        if not args.unpinned:
            os.sched_setaffinity(0, sim_cpu)
        elif not args.browser_anywhere:
            os.sched_setaffinity(0, set(cpus))
        server = WebServer("127.0.0.1", 0, hello=hello()).start()
        page.goto(server.url)
        page.wait_for_selector('#status[data-status="live"]', timeout=30_000)
        if not args.browser_anywhere:
            pin_browser(browser_cpus)
        client = subprocess.Popen(
            [sys.executable, "-c", SOCKET_CLIENT, server.url], stdout=subprocess.PIPE, text=True
        )
        assert client.stdout is not None and client.stdout.readline().strip() == "connected"
        speed: dict[str, list[float]] = {"without": [], "socket": [], "with": [], "spinner": []}
        cpu: dict[str, list[float]] = {"without": [], "socket": [], "with": [], "spinner": []}
        step: dict[str, list[tuple[float, float]]] = {"without": [], "with": []}
        reference = None
        for k in range(args.rounds):
            cases = (("without", None), ("socket", server), ("with", server), ("spinner", None))
            for name, on in cases:
                spinner = None
                if name in ("socket", "spinner"):  # (the browser away)
                    page.goto("about:blank")
                if name == "spinner":
                    spinner = subprocess.Popen([sys.executable, "-c", SPINNER])
                if name == "with":
                    page.goto(server.url)
                    page.wait_for_selector('#status[data-status="live"]', timeout=30_000)
                    if not args.browser_anywhere:
                        pin_browser(browser_cpus)
                sent = server.sent
                summary = main_job(on)
                if spinner is not None:
                    spinner.kill()
                    spinner.wait()
                if on is not None:
                    assert server.sent > sent, "the page got no frames"
                flown = {key: v for key, v in summary.items() if key not in TIMING}
                if reference is None:
                    reference = flown
                assert flown == reference, "a different flight"
                speed[name].append(summary["sim_time_s"] / summary["wall_time_s"])
                cpu[name].append(summary["sim_time_s"] / summary["cpu_time_s"])
            for name, watching in (("without", None), ("with", page)):
                pin = None if args.browser_anywhere else lambda: pin_browser(browser_cpus)
                step[name].append(lockstep(args.seconds, peer, watching, pin))
            print(
                f"round {k + 1}: main job {speed['with'][-1]:.0f}x / {speed['without'][-1]:.0f}x,"
                f" lockstep {step['with'][-1][0]:.0f} / {step['without'][-1][0]:.0f} us per step",
                flush=True,
            )
        server.close()
        client.wait(timeout=30)
        browser.close()
    main_ratio = statistics.median(speed["with"]) / statistics.median(speed["without"])
    main_cpu = statistics.median(cpu["with"]) / statistics.median(cpu["without"])
    lock_ratio = statistics.median(w for w, _ in step["without"]) / statistics.median(
        w for w, _ in step["with"]
    )
    lock_cpu = statistics.median(c for _, c in step["without"]) / statistics.median(
        c for _, c in step["with"]
    )
    socket_ratio = statistics.median(speed["socket"]) / statistics.median(speed["without"])
    socket_cpu = statistics.median(cpu["socket"]) / statistics.median(cpu["without"])
    print(f"main job with a WebSocket client (another process) reading every frame / without:"
          f" {socket_ratio:.3f} of the speed-up ({socket_cpu:.3f} of the CPU speed-up);"
          f" target >= {TARGET_RATIO}")  # fmt: skip
    spin_ratio = statistics.median(speed["spinner"]) / statistics.median(speed["without"])
    spin_cpu = statistics.median(cpu["spinner"]) / statistics.median(cpu["without"])
    print(f"main job beside a process spinning 30% of the time (no page) / alone:"
          f" {spin_ratio:.3f} of the speed-up ({spin_cpu:.3f} of the CPU speed-up)")  # fmt: skip
    print(f"main job with the page / without: {main_ratio:.3f} of the speed-up"
          f" ({main_cpu:.3f} of the CPU speed-up); target >= {TARGET_RATIO}")  # fmt: skip
    print(f"PX4 lockstep ({peer_kind} peer) with the page / without: {lock_ratio:.3f} of the"
          f" steps/s ({lock_cpu:.3f} of the CPU per step); target >= {TARGET_RATIO}")  # fmt: skip
    if errors.errors:
        print(f"JavaScript errors: {errors.errors}")


if __name__ == "__main__":
    main()
