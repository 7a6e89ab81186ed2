"""What ``sitl autopilot`` reports when its flight ends: the summary line and the JSON.

The figures of a ``ClientResult`` (bridge.px4.autopilot_client) in SI, non-finite
values as null in the JSON, written to ``--summary FILE`` and to the terminal.
"""

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import IO, Any

from bridge.px4.autopilot_client import ClientResult


def summary_line(result: ClientResult) -> str:
    """The one-line summary: why it ended, items reached, simulated time, steps."""
    pilot = result.pilot
    summary = pilot.summary()
    total = len(pilot.autopilot.mission_items) if pilot.autopilot is not None else 0
    reached = ", ".join(str(s) for s in summary.reached) or "none"
    return (
        f"sitl autopilot: {result.ended} at t = {pilot.time_s:.3f} s; reached "
        f"{len(summary.reached)} of {total} mission items ({reached}); "
        f"{pilot.steps} steps in {result.wall_s:.1f} s"
    )


def _finite_or_none(value: Any) -> Any:
    """JSON has no NaN: None instead, recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(v) for v in value]
    return value


def summary_json(result: ClientResult) -> dict[str, Any]:
    """The session as JSON-ready data: events, figures (FlightSummary), final state, counts."""
    pilot = result.pilot
    events = pilot.autopilot.events if pilot.autopilot is not None else []
    final: dict[str, Any] = {}
    if pilot.last_state is not None and pilot.home is not None:
        s = pilot.last_state
        north, east = pilot.home.to_ne(s.lat_deg, s.lon_deg)
        final["truth"] = {
            "time_s": s.time_s,
            "lat_deg": s.lat_deg,
            "lon_deg": s.lon_deg,
            "alt_msl_m": s.alt_msl_m,
            "north_m": north,
            "east_m": east,
        }
    if pilot.estimate is not None:
        e = pilot.estimate
        final["estimate"] = {"lat_deg": e.lat_deg, "lon_deg": e.lon_deg, "alt_msl_m": e.alt_msl_m}
    home = pilot.home
    data = {
        "ended": result.ended,
        "time_s": pilot.time_s,
        "steps": pilot.steps,
        "wall_s": result.wall_s,
        "steps_per_s": pilot.steps / result.wall_s if result.wall_s > 0 else None,
        "truth": pilot.config.use_truth,
        "seed": pilot.config.seed,
        "aircraft": pilot.config.aircraft.name,
        "home": None if home is None else [home.lat_deg, home.lon_deg, home.alt_msl_m],
        "mission_items": 0 if pilot.autopilot is None else len(pilot.autopilot.mission_items),
        "stats": vars(result.stats),
        "acks": result.acks,
        "events": [
            {"time_s": e.time_s, "kind": e.kind, "message": e.message, "seq": e.seq, **e.numbers}
            for e in events
        ],
        "summary": asdict(pilot.summary()),
        "final": final,
    }
    return _finite_or_none(data)


def write_outputs(result: ClientResult, summary_path: Path | None) -> None:
    """The summary as JSON, where asked for.

    (The log streams to its file as it comes: ``run_client``'s ``log_sink``.)
    """
    if summary_path is not None:
        summary_path.write_text(json.dumps(summary_json(result), indent=1) + "\n", encoding="utf-8")


def print_line(text: str, out: IO[str]) -> None:
    """One line, flushed (scripts read it as it comes)."""
    print(text, file=out, flush=True)
