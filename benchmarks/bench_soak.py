"""Soak: the memory of a long loiter at --speed max, against the flight's length.

A vehicle is meant to fly until Ctrl-C, so its memory must not grow with the flight
(issue 13, defect 7: the in-memory log grew 6.6 kB per simulated second and the
summary copied all of it into arrays). The child is ``sitl fly --air-start
--no-mavlink --speed max --duration S`` (headless; ``--mavlink``: with the default
ground-station and SDK links): no mission, so it loiters over the home in LOITER
until the duration. A short flight first fills numba's disk cache (compiling the
kernels takes some 150 MB more for the while, and a tree without the ahead-of-time
module compiles them on first use), so that both measured flights load them. Its
resident memory (VmRSS of /proc/PID/status; psutil is not
a dependency) is read at each of its plain progress lines (one per 30 s simulated,
bridge/run/progress.py PLAIN_EVERY_S) and its peak (``os.wait4``'s ru_maxrss, or
the largest VmHWM read) at the end. Prints:

- the growth per simulated hour after the first minute (a least-squares line
  through the samples; the target: under 1 MB per simulated hour), and the largest
  rise over that stretch;
- the peak RSS of the long flight (--hours, 4 by default) against a short one
  (--short-minutes, 10), and their difference.

    python benchmarks/bench_soak.py [--hours 4] [--short-minutes 10] [--mavlink]

Run it on the tree to measure (PYTHONPATH): the numbers are of whichever ``sitl``
it imports.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
TARGET_MB_PER_HOUR = 1.0  # issue 13: growth per simulated hour after the first minute
WARM_UP_S = 60.0  # simulated seconds left out of the growth fit (the first minute)
S_PER_HOUR = 3600.0
KB_PER_MB = 1024.0  # VmRSS and ru_maxrss are in KiB on Linux
# A plain progress line of sitl fly: "t   120.0 s | LOITER | ..."
PROGRESS_LINE = re.compile(r"^t\s+([0-9.]+) s \|")
WIDE_COLUMNS = 120
WARM_UP_FLIGHT_S = 5.0  # simulated seconds of the flight that fills numba's disk cache


@dataclass(frozen=True)
class Soak:
    """One child flight: (simulated time [s], RSS [MB]) samples, peak RSS [MB], speed-up."""

    samples: list[tuple[float, float]]
    peak_mb: float
    sim_s: float
    wall_s: float

    def growth_mb_per_hour(self) -> float:
        """Slope of the least-squares line of RSS against simulated time, after WARM_UP_S."""
        late = [(t, m) for t, m in self.samples if t >= WARM_UP_S]
        if len(late) < 2:
            return float("nan")
        mean_t = sum(t for t, _ in late) / len(late)
        mean_m = sum(m for _, m in late) / len(late)
        sxy = sum((t - mean_t) * (m - mean_m) for t, m in late)
        sxx = sum((t - mean_t) ** 2 for t, _ in late)
        return sxy / sxx * S_PER_HOUR

    def rise_mb(self) -> float:
        """The largest RSS after WARM_UP_S minus the RSS at WARM_UP_S [MB]."""
        late = [m for t, m in self.samples if t >= WARM_UP_S]
        return max(late) - late[0] if late else float("nan")


def status_mb(pid: int, field: str) -> float:
    """A memory field of a live process's /proc/PID/status (VmRSS, VmHWM) [MB].

    NaN once the process has gone.
    """
    try:
        text = Path(f"/proc/{pid}/status").read_text(encoding="ascii")
    except OSError:
        return float("nan")
    match = re.search(rf"^{field}:\s+(\d+) kB", text, re.MULTILINE)
    return int(match.group(1)) / KB_PER_MB if match else float("nan")


def soak(duration_s: float, mavlink: bool) -> Soak:
    """Fly the child loiter for ``duration_s`` simulated seconds, sampling its RSS."""
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "summary.json"
        command = [sys.executable, "-m", "bridge.cli", "fly", "--air-start", "--speed", "max"]
        command += ["--duration", f"{duration_s:g}", "--summary", str(summary)]
        if not mavlink:
            command.append("--no-mavlink")
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}  # (a line as soon as it is printed)
        child = subprocess.Popen(
            command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        assert child.stdout is not None and child.stderr is not None
        samples = []
        peak_mb = 0.0
        for line in child.stdout:
            match = PROGRESS_LINE.match(line)
            if match:
                samples.append((float(match.group(1)), status_mb(child.pid, "VmRSS")))
                peak_mb = max(peak_mb, status_mb(child.pid, "VmHWM"))
        err = child.stderr.read()
        _, status, usage = os.wait4(child.pid, 0)
        if status != 0:
            raise RuntimeError(f"sitl fly failed ({status}): {err[-2000:]}")
        report = json.loads(summary.read_text(encoding="utf-8"))
    peak_mb = max(peak_mb, usage.ru_maxrss / KB_PER_MB)
    return Soak(samples, peak_mb, report["sim_time_s"], report["wall_time_s"])


def main() -> None:
    """Fly the long and the short loiter and print the table (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=4.0, help="the long flight [h simulated]")
    parser.add_argument(
        "--short-minutes", type=float, default=10.0, help="the short flight [min simulated]"
    )
    parser.add_argument("--mavlink", action="store_true", help="with the default links")
    args = parser.parse_args()
    console = Console(width=None if sys.stdout.isatty() else WIDE_COLUMNS)
    with console.status("compiling (or loading) the kernels: a short flight"):
        soak(WARM_UP_FLIGHT_S, args.mavlink)
    with console.status(f"loitering {args.short_minutes:g} simulated minutes"):
        short = soak(args.short_minutes * 60.0, args.mavlink)
    with console.status(f"loitering {args.hours:g} simulated hours"):
        long = soak(args.hours * S_PER_HOUR, args.mavlink)
    links = "default links" if args.mavlink else "headless"
    table = Table(title=f"sitl fly --air-start --speed max loiter, {links}")
    for column in ("flight", "x real time", "RSS at 1 min", "RSS at end", "peak RSS"):
        table.add_column(column, justify="left" if column == "flight" else "right")
    table.add_column("growth after 1 min", justify="right")
    for name, run in ((f"{args.short_minutes:g} min", short), (f"{args.hours:g} h", long)):
        at_one = next((m for t, m in run.samples if t >= WARM_UP_S), float("nan"))
        table.add_row(
            name,
            f"{run.sim_s / run.wall_s:.0f}x",
            f"{at_one:.1f} MB",
            f"{run.samples[-1][1]:.1f} MB" if run.samples else "-",
            f"{run.peak_mb:.1f} MB",
            f"{run.growth_mb_per_hour():+.2f} MB/h (max rise {run.rise_mb():.1f} MB)",
        )
    console.print(table)
    growth = long.growth_mb_per_hour()
    verdict = "PASS" if growth < TARGET_MB_PER_HOUR else "FAIL"
    console.print(
        f"{verdict}: {growth:+.2f} MB per simulated hour after the first minute over "
        f"{args.hours:g} h ({len(long.samples)} samples; target < {TARGET_MB_PER_HOUR:g}); "
        f"peak {long.peak_mb:.1f} MB ({args.hours:g} h) against {short.peak_mb:.1f} MB "
        f"({args.short_minutes:g} min): {long.peak_mb - short.peak_mb:+.1f} MB"
    )


if __name__ == "__main__":
    main()
