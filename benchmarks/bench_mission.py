"""A headless mission at max speed, built-in autopilot in-process, against JSBSim's loop.

Flies the default mission (missions/book-scenario.plan: an air start 1000 m above
Albuquerque, the 20 km pentagon, RTL and loiter) with
``sitl.autopilot.flight.loop.fly_mission`` for --seconds of simulated time, twice: on the
sensors and the estimator (the target: 300x real time, a 10-minute mission in under
2 s), and on ground truth (the sensors sampled but not read, no estimator). The
physics runs at 250 Hz; the autopilot at its loop rate (SCHED_LOOP_RATE, 50 Hz), its
navigation at 10 Hz, and between two updates the world flies the held controls in
one batch of five physics steps, the sensors sampled at the batch's end (the IMU
integrating over it): sitl.autopilot.flight.loop. In the same run, rounds
interleaved (the machines are shared and noisy: only ratios measured together mean
anything), the JSBSim reference loop of benchmarks/bench_physics.py (c172p
``fdm.run()`` at its 120 Hz, physics only) over the same simulated time. Then the
memory figure: the README's main job, ``sitl fly --mission
missions/book-scenario.plan --speed max``, as a child process, its peak RSS
(``os.wait4``'s ru_maxrss) held against 150 MB, on the kernels pip install compiled
ahead of time (sitl/compile/jit.py: no numba loaded) and, for comparison, on numba's JIT
(``SITL_AOT=0``, from the disk cache this process has just filled); and (--profile)
where the time goes, by module and by function.

    python benchmarks/bench_mission.py [--seconds 600] [--rounds 3] [--profile]
"""

import argparse
import cProfile
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from bench_physics import jsbsim_cruise
from rich.console import Console
from rich.table import Table

from sitl.autopilot.flight.loop import FlightResult, fly_mission
from sitl.autopilot.flight.start import trimmed_air_start
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.mission.files import load_mission
from sitl.autopilot.params import params_for
from sitl.compile import jit
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft
from sitl.sim.simulation import SITL_DT_S
from sitl.sim.world import WorldConfig

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_MISSION = ROOT / "missions" / "book-scenario.plan"
TARGET_REAL_TIME = 300.0  # x real time: a 10-minute mission in under 2 s (issue 7)
TARGET_RSS_MB = 150.0  # peak resident memory of a process flying the default mission
JSBSIM_RATE_HZ = 120.0  # c172p's default fdm step (bench_physics.py)
JSBSIM_STEPS = 20_000  # per round: its figure is per step, the loop's length hardly matters
SEED = 1
KB_PER_MB = 1024.0  # ru_maxrss is in KiB on Linux
WIDE_COLUMNS = 130  # the table's width when the output is not a terminal (a log)


def mission_world(
    path: Path = DEFAULT_MISSION,
) -> tuple[WorldConfig, tuple[MissionItem, ...], LocalFrame, Controls]:
    """(world, mission items, home, start controls): trimmed at the first waypoint's altitude.

    The air start of the default mission: the c172 trimmed at its cruise airspeed,
    heading to the first waypoint, in ISA air over a flat field at the home's elevation.
    """
    mission = load_mission(path)
    home = mission.local_frame()
    aircraft = load_aircraft("c172")
    world, controls = trimmed_air_start(
        mission.items, home, aircraft, params_for(aircraft.name), seed=SEED
    )
    return world, mission.items, home, controls


def fly(seconds: float, use_truth: bool) -> FlightResult:
    """The default mission flown for ``seconds`` of simulated time at max speed."""
    world, items, home, controls = mission_world()
    return fly_mission(
        world,
        items,
        use_truth=use_truth,
        duration_s=seconds,
        home=home,
        initial_controls=controls,
    )


def timed_fly(seconds: float, use_truth: bool) -> tuple[float, float, FlightResult]:
    """(x real time by the wall clock, by this process's CPU time, the result)."""
    cpu = time.process_time()
    result = fly(seconds, use_truth)
    cpu = time.process_time() - cpu
    simulated = result.steps * SITL_DT_S
    return simulated / result.wall_s, simulated / cpu, result


def jsbsim_real_time(steps: int) -> tuple[float, float]:
    """x real time of JSBSim's loop (120 Hz), by the wall clock and by CPU time."""
    fdm = jsbsim_cruise()
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        fdm.run()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    simulated = steps / JSBSIM_RATE_HZ
    return simulated / wall, simulated / cpu


def peak_rss_mb(kernels: str) -> float:
    """Peak RSS [MB] of ``sitl fly`` flying the default mission (the README's main job).

    ``kernels``: "aot" (the module pip install built, if it matches the sources) or
    "jit" (``SITL_AOT=0``: numba's JIT from its disk cache, which this process filled).
    """
    env = {**os.environ, "SITL_AOT": "1" if kernels == "aot" else "0"}
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "bridge.cli", "fly", "--mission", str(DEFAULT_MISSION)]
        command += ["--speed", "max", "--summary", str(Path(tmp) / "summary.json")]
        child = subprocess.Popen(
            command, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        _, status, usage = os.wait4(child.pid, 0)
        if status != 0:
            raise RuntimeError(f"sitl fly failed: {child.stderr.read().decode()[-2000:]}")
    return usage.ru_maxrss / KB_PER_MB


def by_module(stats: pstats.Stats) -> list[tuple[str, float]]:
    """Own time [s] summed per file of the project, per library, and for Python's own."""
    totals: dict[str, float] = defaultdict(float)
    for (filename, _, _), (_, _, own, _, _) in stats.stats.items():  # type: ignore[attr-defined]
        if "site-packages" in filename:
            name = "library " + filename.split("site-packages/")[1].split("/")[0]
        elif filename.startswith(str(ROOT)):
            name = str(Path(filename).relative_to(ROOT))
        else:
            name = "Python builtins and stdlib"
        totals[name] += own
    return sorted(totals.items(), key=lambda kv: -kv[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="simulated seconds")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--no-memory", action="store_true", help="skip the RSS child")
    args = parser.parse_args()
    console = Console(width=None if sys.stdout.isatty() else WIDE_COLUMNS)
    with console.status("compiling (or loading) the kernels"):
        fly(2.0, use_truth=False)  # every kernel compiled before anything is timed
        fly(2.0, use_truth=True)
    rss: dict[str, float] = {}
    if not args.no_memory:  # (after the kernels are in numba's disk cache)
        for kernels in ("aot", "jit"):
            with console.status(f"sitl fly on the {kernels} kernels, for its peak RSS"):
                rss[kernels] = peak_rss_mb(kernels)
    steps = round(args.seconds / SITL_DT_S)
    names = ("sensors + estimator", "ground truth", "JSBSim")
    walls: dict[str, list[float]] = {name: [] for name in names}
    cpus: dict[str, list[float]] = {name: [] for name in names}
    for k in range(args.rounds):
        with console.status(f"round {k + 1}: flying on the sensors"):
            wall, cpu, result = timed_fly(args.seconds, use_truth=False)
        walls[names[0]].append(wall)
        cpus[names[0]].append(cpu)
        with console.status(f"round {k + 1}: flying on ground truth"):
            wall, cpu, _ = timed_fly(args.seconds, use_truth=True)
        walls[names[1]].append(wall)
        cpus[names[1]].append(cpu)
        with console.status(f"round {k + 1}: JSBSim's loop"):
            wall, cpu = jsbsim_real_time(JSBSIM_STEPS)
        walls[names[2]].append(wall)
        cpus[names[2]].append(cpu)
    median = {name: statistics.median(v) for name, v in walls.items()}
    median_cpu = {name: statistics.median(v) for name, v in cpus.items()}
    jsbsim, jsbsim_cpu = median["JSBSim"], median_cpu["JSBSim"]
    table = Table(
        title=(
            f"default mission, {args.seconds:.0f} s simulated ({steps} steps at 250 Hz), "
            f"median of {args.rounds} rounds"
        )
    )
    columns = ("case", "x real time", "steps/s", f"{args.seconds:.0f} s in", "vs JSBSim")
    for column in (*columns, "x real time (CPU)", "vs JSBSim (CPU)"):
        table.add_column(column, justify="left" if column == "case" else "right")
    for name, real_time in median.items():
        rate = real_time / (SITL_DT_S if name != "JSBSim" else 1.0 / JSBSIM_RATE_HZ)
        table.add_row(
            name if name != "JSBSim" else "JSBSim c172p loop (physics only, 120 Hz)",
            f"{real_time:.0f}x",
            f"{rate:,.0f}",
            f"{args.seconds / real_time:.2f} s",
            f"{real_time / jsbsim:.3f}",
            f"{median_cpu[name]:.0f}x",
            f"{median_cpu[name] / jsbsim_cpu:.3f}",
        )
    console.print(table)
    console.print(
        "(CPU: this process's CPU time instead of the wall clock, "
        "robust against the other processes of a shared machine)"
    )
    sensors = median["sensors + estimator"]
    console.print(
        f"target {TARGET_REAL_TIME:.0f}x real time on the sensors: "
        f"{sensors / TARGET_REAL_TIME:.2f} of it ({1e6 / (sensors / SITL_DT_S):.1f} us a step; "
        f"the target is {1e6 * SITL_DT_S / TARGET_REAL_TIME:.1f} us); "
        f"mission items reached: {list(result.summary.reached)}"
    )
    if rss:
        aot = rss["aot"]
        console.print(
            f"peak RSS of sitl fly flying the default mission: {aot:.0f} MB "
            f"(target {TARGET_RSS_MB:.0f} MB: {'met' if aot <= TARGET_RSS_MB else 'not met'}; "
            f"{jit.describe()}); on numba's JIT (SITL_AOT=0): {rss['jit']:.0f} MB"
        )
    if args.profile:
        profile(console, min(args.seconds, 120.0))


def profile(console: Console, seconds: float) -> None:
    """Where the time of a flight on the sensors goes (cProfile: slower than without)."""
    profiler = cProfile.Profile()
    profiler.enable()
    fly(seconds, use_truth=False)
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = sum(own for _, own in by_module(stats))
    table = Table(title=f"own time by file, {seconds:.0f} s on the sensors under cProfile")
    table.add_column("file")
    table.add_column("share", justify="right")
    for name, own in by_module(stats)[:14]:
        table.add_row(name, f"{own / total:.0%}")
    console.print(table)
    stats.sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
