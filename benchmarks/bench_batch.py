"""``sitl batch``'s own cost: workers against one, Ray against the pool, against ``sitl fly``.

One suite of the default mission (missions/book-scenario.plan, flown to its end:
seeds x winds x turbulence, 64 cases), measured in one run (the machines are shared
and noisy: only ratios measured together mean anything):

1. ``sitl fly --no-mavlink --speed max`` of the first ``--fly-cases`` cases, one
   process each: the reference per-flight cost (the flight's own wall and CPU time
   from its summary, without the process start).
2. The local pool with 1 worker and with 2 on the 64 cases: flights per minute
   of the whole batch (workers' start included) and the parallel efficiency
   (target: 2 workers >= ``TARGET_SPEEDUP_2`` x 1 worker); the per-flight cost in the
   pool (each case's wall and CPU time) against ``sitl fly``'s (target: within
   ``TARGET_PER_FLIGHT`` of it: no import or kernel load per case).
3. The pool and an embedded Ray (``ray.init`` included, and without it) on the 64
   cases with 2 workers, both from cold workers (each starts its processes, which load
   the kernels) (target: Ray overhead <= ``TARGET_RAY_OVERHEAD``).
4. Every case's summary (less its timings) compared: pool, Ray and ``sitl fly`` must
   be identical, bit for bit.

    python benchmarks/bench_batch.py [--fly-cases 16] [--no-ray]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bridge.batch.cases import Case  # noqa: E402
from bridge.batch.engine import BatchOptions, run_batch  # noqa: E402
from bridge.batch.results import deterministic  # noqa: E402
from bridge.batch.suite import load_suite  # noqa: E402

MISSION = ROOT / "missions" / "book-scenario.plan"
SEEDS = 16
SUITE = f"""
name = "bench"
[defaults]
mission = "{MISSION}"
duration_s = 900.0
[matrix]
wind = ["0@0", "8@270"]
turbulence = ["none", "light"]
seed = {list(range(SEEDS))}
[expect]
outcome = "completed"
"""
SMALL = SEEDS  # cases flown by sitl fly (by default)
TARGET_SPEEDUP_2 = 1.8  # flights/min with 2 workers over 1 (efficiency 0.9 on 2 cores)
TARGET_PER_FLIGHT = 0.05  # the pool's per-flight cost within 5% of sitl fly's
TARGET_RAY_OVERHEAD = 0.10  # Ray's batch wall time over the pool's, less one
SECONDS_PER_MINUTE = 60.0
EXIT_TIMEOUT = 3  # sitl fly: --duration before the mission's end (a case may time out)


def fly(case: Case, summary: Path) -> tuple[dict[str, Any], float]:
    """``sitl fly`` of a case (its options as the batch reads them).

    Returns its summary and the wall time [s] of the whole process.
    """
    s = case.settings
    command = [sys.executable, "-m", "bridge.cli", "fly", "--mission", s["mission"]]
    command += ["--seed", str(s["seed"]), "--wind", s["wind"], "--duration", str(s["duration_s"])]
    if s["turbulence"] != "none":
        command += ["--turbulence", s["turbulence"]]
    command += ["--speed", "max", "--no-mavlink", "--summary", str(summary)]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
    process_s = time.perf_counter() - start
    if done.returncode not in (0, EXIT_TIMEOUT):
        sys.exit(f"{' '.join(command)}: exit {done.returncode}\n{done.stderr}")
    data: dict[str, Any] = json.loads(summary.read_text())
    return data, process_s


def batch(cases: list[Case], out: Path, workers: int, ray: str | None = None) -> tuple[float, list]:
    """Run a batch; (wall seconds of the whole batch, its result lines)."""
    start = time.perf_counter()
    outcome = run_batch(
        cases,
        BatchOptions(out_dir=str(out), workers=workers, ray=ray, plots=False, progress=False),
        out=open(os.devnull, "w"),  # noqa: SIM115  (the table is not measured)
    )
    wall = time.perf_counter() - start
    if outcome.exit_status not in (0, 1) or len(outcome.results) != len(cases):
        sys.exit(f"batch in {out}: exit {outcome.exit_status}")
    for line in outcome.results:  # (the figures are the benchmark's, not the expectations)
        if line["status"] == "error":
            sys.exit(f"{line['name']}: {line['error']}")
    return wall, outcome.results


def median(values: list[float]) -> float:
    """The median."""
    return statistics.median(values)


def main() -> None:
    """Run the measurements and print the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fly-cases", type=int, default=SMALL, help="cases flown by sitl fly")
    parser.add_argument("--no-ray", action="store_true", help="leave Ray out")
    args = parser.parse_args()
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp_text:
        tmp = Path(tmp_text)
        (tmp / "bench.toml").write_text(SUITE)
        cases = list(load_suite(tmp / "bench.toml").cases)
        small = cases[:SMALL]
        batch(small[:2], tmp / "warm", 2)  # the kernels compiled (or loaded) once
        processes: list[float] = []
        flown: dict[str, dict[str, Any]] = {}
        for i, case in enumerate(cases[: args.fly_cases]):
            flown[case.name], process_s = fly(case, tmp / f"fly{i}.json")
            processes.append(process_s)
        wall_1, lines_1 = batch(cases, tmp / "pool1", 1)
        wall_pool, lines_pool = batch(cases, tmp / "pool2", 2)
        wall_2, lines_2 = wall_pool, lines_pool
        ray_walls: tuple[float, float] | None = None
        lines_ray: list = []
        if not args.no_ray:
            import ray

            from bridge.batch.ray_backend import start_embedded

            start = time.perf_counter()
            start_embedded(2)  # as sitl batch --ray starts it
            init_s = time.perf_counter() - start
            wall_ray, lines_ray = batch(cases, tmp / "ray64", 2, ray="local")
            ray.shutdown()
            ray_walls = (wall_ray, init_s)
    load1 = os.getloadavg()

    rate_1 = len(cases) * SECONDS_PER_MINUTE / wall_1
    rate_2 = len(cases) * SECONDS_PER_MINUTE / wall_2
    fly_wall = median([s["wall_time_s"] for s in flown.values()])
    fly_cpu = median([s["cpu_time_s"] for s in flown.values()])
    fly_process = median(processes)
    mine = [ln for ln in lines_1 if ln["name"] in flown]
    in_pool_wall = median([ln["summary"]["wall_time_s"] for ln in mine])
    in_pool_cpu = median([ln["summary"]["cpu_time_s"] for ln in mine])
    flights_1 = sum(ln["summary"]["wall_time_s"] for ln in lines_1)  # the flights alone
    cases_1 = sum(ln["wall_s"] for ln in lines_1)  # with each case's setup and result
    print(f"load average before {load0[0]:.2f} {load0[1]:.2f}, after {load1[0]:.2f} {load1[1]:.2f}"
          f" ({os.cpu_count()} CPUs)")  # fmt: skip
    print(f"sitl fly --no-mavlink, {len(flown)} flights (medians): the flight {fly_wall:.3f} s"
          f" wall, {fly_cpu:.3f} s CPU; the whole process {fly_process:.3f} s")  # fmt: skip
    print(f"  the same flights in a pool worker: {in_pool_wall:.3f} s wall"
          f" ({in_pool_wall / fly_wall - 1:+.1%}), {in_pool_cpu:.3f} s CPU"
          f" ({in_pool_cpu / fly_cpu - 1:+.1%})")  # fmt: skip
    print(f"pool, 1 worker, {len(cases)} cases: {rate_1:.1f} flights/min; the batch's wall"
          f" {wall_1:.1f} s against its flights' {flights_1:.1f} s: per-flight cost"
          f" {wall_1 / flights_1 - 1:+.1%} (the cases' setup and results"
          f" {cases_1 / flights_1 - 1:+.1%}, the rest the worker's start and the driver)"
          f"  target within {TARGET_PER_FLIGHT:.0%}")  # fmt: skip
    cpu_1 = sum(ln["cpu_s"] for ln in lines_1)
    cpu_2 = sum(ln["cpu_s"] for ln in lines_2)
    print(f"  flights per CPU-minute of the workers: 1 worker {len(cases) * 60 / cpu_1:.1f},"
          f" 2 workers {len(cases) * 60 / cpu_2:.1f} ({cpu_1 / cpu_2:.2f} of it)")  # fmt: skip
    print(f"pool, 2 workers: {rate_2:.1f} flights/min: {rate_2 / rate_1:.2f}x of 1 worker,"
          f" efficiency {rate_2 / rate_1 / 2:.2f}  target >= {TARGET_SPEEDUP_2}x")  # fmt: skip
    print(f"pool, 2 workers, {len(cases)} cases: {wall_pool:.1f} s,"
          f" {len(cases) * SECONDS_PER_MINUTE / wall_pool:.1f} flights/min")  # fmt: skip
    if ray_walls is not None:
        wall_ray, init_s = ray_walls
        print(f"Ray embedded, {len(cases)} cases: {wall_ray:.1f} s (+ ray.init {init_s:.1f} s):"
              f" overhead {wall_ray / wall_pool - 1:+.1%} of the pool,"
              f" {(wall_ray + init_s) / wall_pool - 1:+.1%} with ray.init"
              f"  target <= {TARGET_RAY_OVERHEAD:.0%}")  # fmt: skip
    by_pool = {ln["name"]: deterministic(ln["summary"]) for ln in lines_pool}
    same = all(deterministic(s) == by_pool[n] for n, s in flown.items())
    same = same and all(deterministic(ln["summary"]) == by_pool[ln["name"]] for ln in lines_1)
    same = same and all(deterministic(ln["summary"]) == by_pool[ln["name"]] for ln in lines_2)
    if lines_ray:
        same = same and all(deterministic(ln["summary"]) == by_pool[ln["name"]] for ln in lines_ray)
    print(f"identical summaries (pool 1 and 2 workers, pool 64, Ray, sitl fly x {len(flown)}):"
          f" {'yes' if same else 'NO'}")  # fmt: skip
    failed = [ln["name"] for ln in lines_pool if ln["status"] != "passed"]
    print(f"cases not completed (outcome != completed): {len(failed)} {failed[:4]}")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
