"""The printed table of a batch: pass/fail counts and each figure's distribution.

For every figure of ``bridge.batch.expect.BOUNDS`` that any case measured: min,
median, 95th percentile and max over the cases and the case with the largest value
(the worst). A swept profile parameter (an ``aircraft.*`` matrix key: a design study)
groups the figures: one row per figure and parameter value. The failed and error
cases follow, each with its first failed expectation or its error's last line.
"""

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from rich.markup import escape
from rich.table import Table

from bridge.batch.cases import AIRCRAFT_PREFIX, value_text
from bridge.batch.expect import BOUNDS
from bridge.batch.flight import ERROR, FAILED, PASSED

PERCENTILE = 95.0
MAX_LISTED = 20  # failed cases listed in the table (results.jsonl has them all)


def figure_values(results: Sequence[Mapping[str, Any]], figure: str) -> list[tuple[float, str]]:
    """(value, case name) of every case that measured ``figure``."""
    return [
        (float(line["summary"][figure]), str(line["name"]))
        for line in results
        if line.get("summary") and line["summary"].get(figure) is not None
    ]


def counts(results: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Cases per status."""
    return {s: sum(1 for line in results if line["status"] == s) for s in (PASSED, FAILED, ERROR)}


def design_keys(results: Sequence[Mapping[str, Any]]) -> list[str]:
    """The swept profile parameters (``aircraft.*`` matrix keys), in order."""
    keys: dict[str, None] = {}
    for line in results:
        keys.update(
            dict.fromkeys(k for k in line.get("swept", {}) if k.startswith(AIRCRAFT_PREFIX))
        )
    return list(keys)


def _row(values: list[tuple[float, str]]) -> list[str]:
    numbers = np.array([v for v, _ in values])
    worst = max(values)[1]
    return [
        str(len(values)),
        f"{numbers.min():.3g}",
        f"{np.median(numbers):.3g}",
        f"{np.percentile(numbers, PERCENTILE):.3g}",
        f"{numbers.max():.3g}",
        escape(worst),
    ]


def batch_table(results: Sequence[Mapping[str, Any]], title: str) -> Table:
    """The table (module docstring) of result lines."""
    n = counts(results)
    table = Table(
        title=f"{title}: {len(results)} cases, {n[PASSED]} passed, {n[FAILED]} failed,"
        f" {n[ERROR]} errors"
    )
    groups = design_keys(results)
    table.add_column("figure", no_wrap=True)
    for key in groups:
        table.add_column(key.removeprefix(AIRCRAFT_PREFIX), no_wrap=True)
    for column in ("cases", "min", "median", f"p{PERCENTILE:g}", "max"):
        table.add_column(column, justify="right", no_wrap=True)
    table.add_column("worst case", overflow="fold")
    for figure in BOUNDS:
        if not figure_values(results, figure):
            continue
        if not groups:
            table.add_row(figure, *_row(figure_values(results, figure)))
            continue
        combos: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
        for line in results:
            combo = tuple(value_text(line.get("swept", {}).get(k, "-")) for k in groups)
            combos.setdefault(combo, []).append(line)
        for combo, lines in combos.items():
            values = figure_values(lines, figure)
            if values:
                table.add_row(figure, *combo, *_row(values))
    bad = [line for line in results if line["status"] != PASSED]
    for line in bad[:MAX_LISTED]:
        if line["status"] == ERROR:
            why = (str(line.get("error") or "").strip().splitlines() or ["error"])[-1]
        else:
            why = line["failures"][0]["message"]
        table.add_row(
            f"[red]{line['status']}[/red]",
            *([""] * len(groups)),
            "",
            "",
            "",
            "",
            "",
            escape(f"{line['name']}: {why}"),
        )
    if len(bad) > MAX_LISTED:
        table.add_row("...", *([""] * (len(groups) + 6)))
    return table
