"""Physics steps per second of one aircraft, side by side with JSBSim's c172p.

Runs both in one process, interleaved in rounds (the machines are shared and noisy:
only ratios measured in the same run mean anything), and prints the median of the
rounds. Also reports what numba costs: import time and installed size.

    python benchmarks/bench_physics.py [--rounds 5] [--steps 20000]
"""

import argparse
import importlib.util
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from sitl.environment.conditions import Environment
from sitl.model.integrators import INTEGRATOR_EULER, INTEGRATOR_RK4
from sitl.profile.aircraft import load_aircraft
from sitl.sim.simulation import SITL_DT_S, Simulation, SimulationConfig, advance, advance_many
from sitl.sim.trim import trim

KNOTS_44_MPS = 85.53  # 44 m/s in knots, the book's cruise


def jsbsim_cruise() -> Any:
    """JSBSim's c172p in cruise at 1000 m, 44 m/s, engine running, after 100 steps."""
    import jsbsim

    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.load_model("c172p")
    fdm["ic/h-sl-ft"] = 3281.0
    fdm["ic/vt-kts"] = KNOTS_44_MPS
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/throttle-cmd-norm"] = 0.7
    for _ in range(100):
        fdm.run()
    return fdm


def jsbsim_step_us(steps: int) -> float:
    """Microseconds per fdm.run() of JSBSim c172p in cruise at 1000 m."""
    fdm = jsbsim_cruise()
    start = time.perf_counter()
    for _ in range(steps):
        fdm.run()
    return (time.perf_counter() - start) / steps * 1e6


def ours_step_us(steps: int, method: int, mode: str) -> float:
    """Microseconds per step of our model: one kernel call per step, batched, or the API."""
    profile = load_aircraft("c172")
    env = Environment()
    t = trim(profile, env, airspeed_mps=44.0, alt_m=1000.0)
    if mode == "api":
        config = SimulationConfig(integrator="rk4" if method == INTEGRATOR_RK4 else "euler")
        sim = Simulation(profile, env, t.state, config)
        start = time.perf_counter()
        for _ in range(steps):
            sim.step(t.controls)
        return (time.perf_counter() - start) / steps * 1e6
    x, u = t.state.to_array(), t.controls.to_array()
    a, e = profile.pack(), env.pack()
    x = advance(method, x, u, a, e, SITL_DT_S)  # compiled (or loaded from the cache) here
    start = time.perf_counter()
    if mode == "batched":
        x = advance_many(method, x, u, a, e, SITL_DT_S, steps)
    else:
        for _ in range(steps):
            x = advance(method, x, u, a, e, SITL_DT_S)
    elapsed = time.perf_counter() - start
    assert np.all(np.isfinite(x))
    return elapsed / steps * 1e6


def numba_costs() -> tuple[float, float]:
    """(import time of numba [s], installed size of numba + llvmlite [MB])."""
    code = "import time; t = time.perf_counter(); import numba; print(time.perf_counter() - t)"
    seconds = float(subprocess.check_output([sys.executable, "-c", code], text=True))
    size = 0
    for name in ("numba", "llvmlite"):
        spec = importlib.util.find_spec(name)
        if spec and spec.origin:
            root = Path(spec.origin).parent
            size += sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    return seconds, size / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20_000)
    args = parser.parse_args()

    cases = {
        "JSBSim c172p fdm.run() (120 Hz)": lambda: jsbsim_step_us(args.steps),
        "ours RK4, one kernel call a step": lambda: ours_step_us(
            args.steps, INTEGRATOR_RK4, "call"
        ),
        "ours RK4, Simulation.step() API": lambda: ours_step_us(args.steps, INTEGRATOR_RK4, "api"),
        "ours RK4, batched in the kernel": lambda: ours_step_us(
            args.steps, INTEGRATOR_RK4, "batched"
        ),
        "ours Euler, one kernel call a step": lambda: ours_step_us(
            args.steps, INTEGRATOR_EULER, "call"
        ),
    }
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.rounds):
        for name, run in cases.items():
            samples[name].append(run())
    median = {name: statistics.median(v) for name, v in samples.items()}
    reference = median["JSBSim c172p fdm.run() (120 Hz)"]

    table = Table(title=f"physics step, median of {args.rounds} rounds of {args.steps} steps")
    table.add_column("case")
    table.add_column("us/step", justify="right")
    table.add_column("steps/s", justify="right")
    table.add_column("speed vs JSBSim", justify="right")
    for name, us in median.items():
        table.add_row(name, f"{us:.2f}", f"{1e6 / us:,.0f}", f"{reference / us:.2f}x")
    console = Console()
    console.print(table)
    seconds, megabytes = numba_costs()
    console.print(
        f"numba: import {seconds * 1e3:.0f} ms, numba + llvmlite installed {megabytes:.0f} MB"
    )


if __name__ == "__main__":
    main()
