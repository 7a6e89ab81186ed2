"""The c172's modes and control powers beside JSBSim's c172p, and each response overlaid.

Flies the manoeuvres of sitl.sim.mode_fit (elevator pulse, doublet and step, rudder
doublet, aileron steps and pulse) from level trims at 50 m/s TAS, 1000 m and at 35 m/s,
sea level, in JSBSim's c172p (tests/support/jsbsim_dynamics.py) and in our c172, prints
the figures side by side (and book-c172's at its 44 m/s sea-level cruise, for the
record), and draws every response with both models overlaid:

    python benchmarks/c172_dynamics_figures.py OUT.png [--markdown]

``--markdown`` prints the table as the README's. The PNG goes where OUT.png says.
"""

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "support"))

import matplotlib

matplotlib.use("Agg")
import jsbsim_dynamics as jd
import matplotlib.pyplot as plt
import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from sitl.profile.aircraft import load_aircraft
from sitl.sim import manoeuvres, mode_fit
from sitl.sim.manoeuvres import Manoeuvre, Response
from sitl.sim.mode_fit import Figures

CONDITIONS = ((50.0, 1000.0), (35.0, 0.0))  # (TAS [m/s], altitude [m])
BOOK_CONDITION = (44.0, 0.0)  # book-c172 flies level at one speed per density
Recorded = dict[Manoeuvre, Response]


def recording(fly: Callable[[Manoeuvre, float], Response], into: Recorded) -> mode_fit.Flyer:
    """A flyer that keeps each response it flies in ``into``."""

    def flyer(manoeuvre: Manoeuvre, duration_s: float) -> Response:
        into[manoeuvre] = fly(manoeuvre, duration_s)
        return into[manoeuvre]

    return flyer


def rows(f: Figures) -> list[tuple[str, float, str]]:
    """(figure, value, format) of one model's figures."""
    return [
        ("phugoid period [s]", f.phugoid.period_s, ".1f"),
        ("phugoid damping [-]", f.phugoid.damping_ratio, ".3f"),
        ("short period frequency [rad/s]", f.short_period.natural_frequency_radps, ".2f"),
        ("short period damping [-]", f.short_period.damping_ratio, ".2f"),
        ("peak pitch rate per unit elevator [deg/s]", f.pitch_rate_per_unit_degps, ".1f"),
        ("load factor per unit elevator, 2.5 s [g]", f.load_factor_per_unit, ".2f"),
        ("Dutch roll period [s]", f.dutch_roll.period_s, ".2f"),
        ("Dutch roll damping [-]", f.dutch_roll.damping_ratio, ".3f"),
        ("peak sideslip per unit rudder [deg]", f.sideslip_per_unit_deg, ".1f"),
        ("roll-mode time constant [s]", f.roll_time_constant_s, ".3f"),
        ("roll rate per unit aileron, right [deg/s]", f.roll_rate_right_per_unit_degps, ".1f"),
        ("roll rate per unit aileron, left [deg/s]", f.roll_rate_left_per_unit_degps, ".1f"),
        ("roll rate per unit aileron, mean [deg/s]", f.roll_rate_mean_per_unit_degps, ".1f"),
        ("spiral: time to half (-) or double (+) [s]",
         math.copysign(f.spiral_time_s, f.spiral_rate_1ps), ".0f"),
    ]  # fmt: skip


PANELS: list[tuple[Manoeuvre | str, str, str, float]] = [
    # (manoeuvre, Response field, label, duration shown [s])
    (mode_fit.PHUGOID_PULSE, "airspeed_mps", "phugoid: TAS [m/s]", 100.0),
    (mode_fit.ELEVATOR_DOUBLET, "q_radps", "elevator doublet: q [deg/s]", 4.0),
    (mode_fit.ELEVATOR_STEP, "load_factor", "elevator step: n [g]", 2.5),
    (mode_fit.RUDDER_DOUBLET, "beta_rad", "rudder doublet: beta [deg]", 14.0),
    ("roll", "p_radps", "aileron +-0.3 steps: p [deg/s]", 1.0),
    (mode_fit.SPIRAL_PULSE, "roll_rad", "aileron pulse: bank [deg]", 120.0),
]


def series(response: Response, name: str) -> np.ndarray:
    """A response's field, angles in degrees."""
    values: np.ndarray = getattr(response, name)
    return np.degrees(values) if name.endswith("rad") or name.endswith("radps") else values


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="PNG file to write")
    parser.add_argument("--markdown", action="store_true", help="print the README table")
    args = parser.parse_args(argv)
    if args.out.suffix.lower() != ".png":
        parser.error(f"{args.out}: the plot is a .png file")
    console = Console()
    c172, book = load_aircraft("c172"), load_aircraft("book-c172")
    results: dict[tuple[str, float, float], tuple[Figures, Recorded]] = {}
    models: list[tuple[str, float, float]] = [
        (model, tas, alt) for tas, alt in CONDITIONS for model in ("jsbsim", "c172")
    ] + [("book-c172", *BOOK_CONDITION)]
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("manoeuvres", total=len(models))
        for model, tas, alt in models:
            recorded: Recorded = {}
            if model == "jsbsim":
                fly = recording(lambda m, d, t=tas, h=alt: jd.fly(h, t, m, d), recorded)
            else:
                aircraft = c172 if model == "c172" else book
                fly = recording(
                    lambda m, d, a=aircraft, t=tas, h=alt: manoeuvres.fly(a, h, t, m, d), recorded
                )
            results[(model, tas, alt)] = (mode_fit.measure(fly), recorded)
            progress.advance(task)

    table = Table(title="c172 against JSBSim's c172p: modes and control powers")
    table.add_column("figure")
    markdown = []
    header = ["figure"]
    for tas, alt in CONDITIONS:
        for name in ("JSBSim", "c172", "diff"):
            table.add_column(f"{name} {tas:.0f} m/s {alt:.0f} m", justify="right")
            header.append(f"{name} {tas:.0f} m/s {alt:.0f} m")
    table.add_column(f"book-c172 {BOOK_CONDITION[0]:.0f} m/s sea level", justify="right")
    header.append(f"book-c172 {BOOK_CONDITION[0]:.0f} m/s 0 m")
    book_rows = rows(results[("book-c172", *BOOK_CONDITION)][0])
    for i, (label, _, fmt) in enumerate(book_rows):
        cells = []
        for tas, alt in CONDITIONS:
            theirs = rows(results[("jsbsim", tas, alt)][0])[i][1]
            ours = rows(results[("c172", tas, alt)][0])[i][1]
            cells += [f"{theirs:{fmt}}", f"{ours:{fmt}}", f"{100.0 * (ours / theirs - 1.0):+.0f}%"]
        cells.append(f"{book_rows[i][1]:{fmt}}")
        table.add_row(label, *cells)
        markdown.append(f"| {label} | " + " | ".join(cells) + " |")
    console.print(table)
    if args.markdown:
        print("| " + " | ".join(header) + " |")
        print("|---" + "|---:" * (len(header) - 1) + "|")
        print("\n".join(markdown))

    fig, axes = plt.subplots(len(CONDITIONS), len(PANELS), figsize=(18, 5.5))
    for row, (tas, alt) in enumerate(CONDITIONS):
        for col, (manoeuvre, name, label, shown_s) in enumerate(PANELS):
            ax = axes[row, col]
            for model, style in (("jsbsim", "k-"), ("c172", "r--")):
                recorded = results[(model, tas, alt)][1]
                if manoeuvre == "roll":
                    picked = [m for m in recorded if m.surface == "aileron" and m.kind == "step"]
                else:
                    assert isinstance(manoeuvre, Manoeuvre)
                    picked = [manoeuvre]
                for i, m in enumerate(picked):
                    r = recorded[m]
                    y = series(r, name)
                    ax.plot(r.time_s, y - (y[0] if name != "airspeed_mps" else 0.0), style,
                            lw=1.0, label=("JSBSim c172p" if model == "jsbsim" else "c172")
                            if i == 0 else None)  # fmt: skip
            ax.set_xlim(0.0, shown_s)
            ax.set_title(f"{label}\n{tas:.0f} m/s, {alt:.0f} m", fontsize=8)
            ax.tick_params(labelsize=7)
            if row == len(CONDITIONS) - 1:
                ax.set_xlabel("time [s]", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=60)
    console.print(f"plot written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
