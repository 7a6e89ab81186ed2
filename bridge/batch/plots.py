"""The batch's plots in DIR: ground tracks, figure distributions, touchdowns, sweeps.

- ``tracks.png``: every case's ground track (north/east of its home [m]) over the
  mission's items, the failed ones in red;
- ``figures.png``: a histogram per figure measured (cross-track, altitude error, ...),
  its worst case named;
- ``touchdowns.png`` (runway missions): the touchdown points along and across the
  approach line, about the NAV_LAND point;
- ``sweep.png`` (design studies): each figure against each swept profile parameter.

matplotlib's Agg backend: no display needed.
"""

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from bridge.batch.cases import AIRCRAFT_PREFIX
from bridge.batch.expect import BOUNDS
from bridge.batch.flight import PASSED
from bridge.batch.table import design_keys, figure_values
from sitl.profile.overrides import parse_quantity

DPI = 110
MAX_TRACKS = 400  # drawn on tracks.png (the first ones; the file stays readable)
HIST_BINS = 20


def _mission_points(line: Mapping[str, Any]) -> list[tuple[float, float]]:
    """The mission's items with a position, north/east of its home [m] (none if unreadable)."""
    from bridge.run.builtin import load_plan

    base = line.get("base_dir")
    mission = line.get("settings", {}).get("mission")
    if not mission:
        return []
    path = Path(mission) if Path(mission).is_absolute() or base is None else Path(base, mission)
    try:
        plan = load_plan(str(path))
    except (OSError, ValueError):
        return []
    return [plan.home.to_ne(i.lat_deg, i.lon_deg) for i in plan.items if i.lat_deg or i.lon_deg]


def plot_tracks(results: Sequence[Mapping[str, Any]], path: Path) -> None:
    """tracks.png (module docstring)."""
    fig, ax = plt.subplots(figsize=(7, 7))
    drawn: set[str] = set()
    for line in results[:MAX_TRACKS]:
        track = line.get("track_ne_m") or []
        if track:
            north, east = zip(*track, strict=True)
            bad = line["status"] != PASSED
            ax.plot(
                east,
                north,
                lw=1.2 if bad else 0.6,
                color="tab:red" if bad else "tab:blue",
                alpha=0.9 if bad else 0.4,
            )
        mission = str(line.get("settings", {}).get("mission"))
        if mission not in drawn:
            drawn.add(mission)
            points = _mission_points(line)
            if points:
                n, e = zip(*points, strict=True)
                ax.plot(e, n, "k--", lw=0.8, marker="o", ms=4)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"ground tracks of {len(results)} cases (red: failed)")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)


def plot_figures(results: Sequence[Mapping[str, Any]], path: Path) -> bool:
    """figures.png (module docstring); False when no figure was measured."""
    figures = [f for f in BOUNDS if figure_values(results, f)]
    if not figures:
        return False
    cols = 3
    rows = (len(figures) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, figure in zip(axes.flat, figures, strict=False):
        values = figure_values(results, figure)
        ax.hist([v for v, _ in values], bins=HIST_BINS, color="tab:blue")
        worst_value, worst = max(values)
        ax.set_title(f"{figure}\nworst {worst_value:.3g}: {worst}", fontsize=7)
    for ax in list(axes.flat)[len(figures) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True


def plot_touchdowns(results: Sequence[Mapping[str, Any]], path: Path) -> bool:
    """touchdowns.png (module docstring); False without a touchdown measured."""
    points = [
        (s["touchdown_along_m"], s["touchdown_cross_m"], line["status"] == PASSED)
        for line in results
        if (s := line.get("summary")) and s.get("touchdown_along_m") is not None
    ]
    if not points:
        return False
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for along, cross, ok in points:
        ax.plot(along, cross, "o", ms=4, color="tab:blue" if ok else "tab:red")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.axvline(0.0, color="k", lw=0.6, ls="--")
    ax.set_xlabel("along the approach past the NAV_LAND point [m]")
    ax.set_ylabel("right of the centreline [m]")
    ax.set_title(f"touchdown points of {len(points)} cases (red: failed)")
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return True


def plot_sweep(results: Sequence[Mapping[str, Any]], path: Path) -> bool:
    """sweep.png (module docstring); False without a swept profile parameter."""
    keys = design_keys(results)
    swept = [line for line in results if any(k in line.get("swept", {}) for k in keys)]
    figures = [f for f in BOUNDS if figure_values(swept, f)]
    if not keys or not figures:
        return False
    fig, axes = plt.subplots(
        len(figures), len(keys), figsize=(4.5 * len(keys), 2.6 * len(figures)), squeeze=False
    )
    for col, key in enumerate(keys):
        for row, figure in enumerate(figures):
            ax = axes[row][col]
            xs, ys = [], []
            unit = ""
            for line in results:
                summary, raw = line.get("summary"), line.get("swept", {}).get(key)
                if summary is None or summary.get(figure) is None or raw is None:
                    continue
                value, unit = parse_quantity(key, raw)
                xs.append(value)
                ys.append(summary[figure])
            ax.plot(xs, ys, "o", ms=4)
            ax.set_ylabel(figure, fontsize=7)
            ax.set_xlabel(f"{key.removeprefix(AIRCRAFT_PREFIX)} [{unit}]", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return True


def write_plots(results: Sequence[Mapping[str, Any]], out_dir: str | Path) -> list[Path]:
    """Every plot that has data, in ``out_dir``; the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "tracks.png"]
    plot_tracks(results, written[0])
    for name, plot in (
        ("figures.png", plot_figures),
        ("touchdowns.png", plot_touchdowns),
        ("sweep.png", plot_sweep),
    ):
        if plot(results, out / name):
            written.append(out / name)
    return written
