"""results.jsonl: one JSON line per finished case, written as each finishes.

A line holds the case's ``name``, ``suite``, ``settings`` and ``swept`` values, its
``status`` (passed, failed, error), the ``failures`` (each expectation that did not
hold, with the value measured), the full ``summary`` (bridge.run.summary.FlightReport
as JSON; null for an error), the ``error`` (a traceback; null otherwise), the
``track_ne_m`` kept for the plots, ``wall_s`` and ``cpu_s``. Each line is flushed as it
is written, so an interrupted batch keeps every case that finished; ``read_results``
skips a last line cut short by a kill, and ``--resume DIR`` flies only the cases whose
names are not in the file.

``deterministic(summary)`` is the part of a summary that depends only on the case:
without the wall and CPU times (the same case gives the same one, bit for bit, from the
pool, from Ray and from ``sitl fly``).
"""

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

RESULTS_FILE = "results.jsonl"
TIMING_FIELDS = ("wall_time_s", "cpu_time_s", "speedup")  # of a summary: the machine's


def deterministic(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A summary without its timing fields (module docstring)."""
    return {k: v for k, v in summary.items() if k not in TIMING_FIELDS}


def read_results(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The result lines of a results.jsonl (none if there is no file).

    A cut last line is skipped; any other line that is not a result raises ValueError.
    """
    path = Path(path)
    if not path.is_file():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()
    results: list[dict[str, Any]] = []
    for number, text in enumerate(lines, 1):
        if not text.strip():
            continue
        try:
            line = json.loads(text)
        except json.JSONDecodeError:
            if number == len(lines):
                break  # written when the batch was killed: that case flies again
            raise ValueError(f"{path}:{number}: not a result line") from None
        if not isinstance(line, dict) or "name" not in line or "status" not in line:
            raise ValueError(f"{path}:{number}: not a result line")
        results.append(line)
    return results


class ResultsWriter:
    """Appends result lines to DIR/results.jsonl, each flushed when written."""

    def __init__(self, out_dir: str | os.PathLike[str], append: bool) -> None:
        """Open (``append``: after the lines already there, for --resume) or start afresh."""
        self.path = Path(out_dir) / RESULTS_FILE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if append and self.path.is_file():
            self._cut_partial_line()
        self._file: IO[str] = self.path.open("a" if append else "w", encoding="utf-8")

    def _cut_partial_line(self) -> None:
        """Drop a last line without its newline (a write cut by a kill)."""
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            self.path.write_bytes(data[: data.rfind(b"\n") + 1])

    def write(self, line: Mapping[str, Any]) -> None:
        """One result line, flushed (NaN never written: the summary has finite or null)."""
        self._file.write(json.dumps(line, allow_nan=False, separators=(",", ":")) + "\n")
        self._file.flush()

    def close(self) -> None:
        """Close the file."""
        self._file.close()
