"""The main job's own cost: ``sitl fly`` with its default links against ``--no-mavlink``.

The README's main job, ``sitl fly --mission missions/book-scenario.plan --speed max``,
as a user runs it: the vehicle on its default links (udpout to 127.0.0.1:14550 and
14540, bridge.run.builtin) streaming telemetry, against the same flight with
``--no-mavlink``. Each round runs both as child processes, back to back (the
machines are shared and noisy: only ratios measured together mean anything), and
reads their ``--summary``: the speed-up (simulated over wall seconds) and the CPU
time. The report: the median of the rounds of each, and their ratio (target:
``TARGET_RATIO``, issue 13, "The main job's own cost"); the CPU ratio beside it is
robust against the other processes of a shared machine. The flights must be the
same (the links never change a flight): their summaries are compared too.

    python benchmarks/bench_links.py [--rounds 3]
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "book-scenario.plan"
TARGET_RATIO = 0.85  # of --no-mavlink's speed-up, with the default links on
CASES = {"default links": (), "--no-mavlink": ("--no-mavlink",)}
# The summary's fields that say what was flown (the timing fields differ run to run).
TIMING_FIELDS = frozenset({"wall_time_s", "cpu_time_s", "speedup"})
EXIT_TIMEOUT = 3  # sitl fly's exit status when --duration ends the flight (README)


def fly(extra: tuple[str, ...], summary: Path, ok: int = 0) -> dict[str, object]:
    """Run the main job once (with ``extra`` arguments; exit ``ok``); its summary."""
    command = [sys.executable, "-m", "bridge.cli", "fly", "--mission", str(MISSION)]
    command += ["--speed", "max", "--summary", str(summary), *extra]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
    if done.returncode != ok:
        sys.exit(f"{' '.join(command)}: exit {done.returncode}\n{done.stderr}")
    data: dict[str, object] = json.loads(summary.read_text())
    return data


def flown(summary: dict[str, object]) -> dict[str, object]:
    """The summary without its timing fields: what was flown."""
    return {k: v for k, v in summary.items() if k not in TIMING_FIELDS}


def main() -> None:
    """Run the rounds and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    speedups: dict[str, list[float]] = {name: [] for name in CASES}
    cpu_speedups: dict[str, list[float]] = {name: [] for name in CASES}
    ratios: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        warm = ("--no-mavlink", "--duration", "5")  # the kernels compiled (or loaded) first
        fly(warm, Path(tmp) / "warm.json", ok=EXIT_TIMEOUT)
        reference: dict[str, object] | None = None
        for k in range(args.rounds):
            summaries = {}
            for name, extra in CASES.items():
                summary = fly(extra, Path(tmp) / f"{k}-{len(summaries)}.json")
                summaries[name] = summary
                sim_s = float(summary["sim_time_s"])  # type: ignore[arg-type]
                speedups[name].append(float(summary["speedup"]))  # type: ignore[arg-type]
                cpu_speedups[name].append(sim_s / float(summary["cpu_time_s"]))  # type: ignore[arg-type]
                if reference is None:
                    reference = flown(summary)
                elif flown(summary) != reference:
                    sys.exit(f"round {k + 1}, {name}: a different flight than the first")
            links, alone = (speedups[name][-1] for name in CASES)
            ratios.append(links / alone)
            print(
                f"round {k + 1}: {links:.0f}x with links, {alone:.0f}x without: {links / alone:.3f}"
            )
    median = {name: statistics.median(v) for name, v in speedups.items()}
    median_cpu = {name: statistics.median(v) for name, v in cpu_speedups.items()}
    print(f"\nthe main job ({MISSION.name}, --speed max), median of {args.rounds} rounds:")
    print(f"{'case':<16}{'x real time':>14}{'x real time (CPU)':>20}")
    for name in CASES:
        print(f"{name:<16}{median[name]:>13.0f}x{median_cpu[name]:>19.0f}x")
    links, alone = (median[name] for name in CASES)
    links_cpu, alone_cpu = (median_cpu[name] for name in CASES)
    ratio = links / alone
    print(
        f"ratio with links / without: {ratio:.3f} (medians; per round: median "
        f"{statistics.median(ratios):.3f}), CPU {links_cpu / alone_cpu:.3f}; "
        f"target {TARGET_RATIO}: {'met' if ratio >= TARGET_RATIO else 'not met'}"
    )


if __name__ == "__main__":
    main()
