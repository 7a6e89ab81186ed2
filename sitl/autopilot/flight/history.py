"""The flight log as it is kept: a bounded window of recent rows, running figures, a file.

A flight may run until Ctrl-C, so nothing here grows with it. ``FlightHistory``
takes one log row (sitl.autopilot.flight.log C_* columns) per record interval; every
``FOLD_ROWS`` rows it folds the new rows into its running figures
(sitl.autopilot.flight.summary.FlightFigures) and hands them to its ``sink`` (if
any: ``NpyLogWriter.write`` streams the whole log to a .npy file), and it keeps
only the last ``keep_rows`` rows in memory for whoever reads rows (``rows()``).
Memory: at most ``keep_rows + FOLD_ROWS`` rows of LOG_COLUMNS float64.
"""

from array import array
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

import numpy as np

from sitl.autopilot.flight.log import LOG_COLUMNS
from sitl.autopilot.flight.summary import FlightFigures, FlightSummary
from sitl.autopilot.status import AutopilotEvent

# Rows folded into the figures (and written) at a time: 41 s at 25 Hz, 270 kB.
FOLD_ROWS = 1024

# Rows kept by default: 2 simulated minutes at 25 Hz (one row per 10 steps of 250 Hz),
# 790 kB. The runners read no rows (their reports come from the figures); the longest
# stretch a test of a FlightLoop reads back is 87 s (tests/missions/
# test_autopilot_failsafe.py); fly_mission keeps its whole flight.
DEFAULT_KEEP_ROWS = 3_000

RowSink = Callable[[np.ndarray], None]


class FlightHistory:
    """The rows of a flight: the last ``keep_rows`` kept, all of them in the figures.

    ``sink(block)``, if given, gets every row once, in order, in (n, LOG_COLUMNS)
    blocks (at each fold and at ``flush``).
    """

    def __init__(
        self,
        keep_rows: int = DEFAULT_KEEP_ROWS,
        sink: RowSink | None = None,
        figures: FlightFigures | None = None,
    ) -> None:
        """An empty history; ValueError unless ``keep_rows`` >= 0."""
        if keep_rows < 0:
            raise ValueError(f"keep_rows must be >= 0, got {keep_rows}")
        self.keep_rows = keep_rows
        self.sink = sink
        self.figures = figures if figures is not None else FlightFigures()
        self._rows = array("d")  # the kept rows then the unfolded ones, flat
        self._folded = 0  # rows at the start of _rows already folded
        self.count = 0  # rows appended, all told

    def append(self, row: list[float]) -> None:
        """One row (LOG_COLUMNS floats), after the rows before it."""
        self._rows.fromlist(row)  # (a list's floats: twice as fast as extend)
        self.count += 1
        if len(self._rows) // LOG_COLUMNS - self._folded >= FOLD_ROWS:
            self.flush()

    def flush(self) -> None:
        """Fold the unfolded rows into the figures and the sink; trim to ``keep_rows``."""
        n = len(self._rows) // LOG_COLUMNS
        if n > self._folded:
            block = np.frombuffer(self._rows[self._folded * LOG_COLUMNS :])
            block = block.reshape(-1, LOG_COLUMNS)
            self.figures.add(block)
            if self.sink is not None:
                self.sink(block)
        drop = max(0, n - self.keep_rows)
        if drop:
            del self._rows[: drop * LOG_COLUMNS]
        self._folded = n - drop

    @property
    def kept(self) -> int:
        """Rows in memory now (at most ``keep_rows + FOLD_ROWS``)."""
        return len(self._rows) // LOG_COLUMNS

    def rows(self) -> np.ndarray:
        """The rows in memory (a copy, (n, LOG_COLUMNS)): the last ``keep_rows`` or more."""
        return np.frombuffer(self._rows).copy().reshape(-1, LOG_COLUMNS)

    def summary(self, events: Sequence[AutopilotEvent], crashed: bool = False) -> FlightSummary:
        """The figures of every row so far (FlightFigures.summary)."""
        self.flush()
        return self.figures.summary(events, crashed)

    @property
    def distance_flown_m(self) -> float:
        """Ground distance [m] along the logged truth track of every row so far."""
        self.flush()
        return self.figures.distance_flown_m


# The .npy header (format version 1.0) reserved at the start of the file: magic (6),
# version (2), header length (2), then the header dict padded with spaces to this
# many bytes in all (a multiple of 64, numpy's alignment); the row count is written
# into it at close.
_NPY_MAGIC = b"\x93NUMPY\x01\x00"
_NPY_HEADER_BYTES = 128


def _npy_header(rows: int) -> bytes:
    text = f"{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, {LOG_COLUMNS}), }}"
    size = _NPY_HEADER_BYTES - len(_NPY_MAGIC) - 2
    body = text.ljust(size - 1).encode("latin1") + b"\n"
    return _NPY_MAGIC + len(body).to_bytes(2, "little") + body


class NpyLogWriter:
    """The whole log streamed to a .npy file: (rows, LOG_COLUMNS) float64.

    Row blocks are written as they come (``write``, a FlightHistory sink); the row
    count goes into the header at ``close``. A context manager; ``np.load`` reads the
    file once closed.
    """

    def __init__(self, path: str | Path) -> None:
        """Create (or replace) ``path``; OSError if it cannot be written."""
        self.path = Path(path)
        self.rows = 0
        self._file: BinaryIO | None = open(self.path, "wb")  # noqa: SIM115 (closed by close)
        self._file.write(_npy_header(0))

    def write(self, block: np.ndarray) -> None:
        """Append rows ((n, LOG_COLUMNS) float64); ValueError after ``close``."""
        if self._file is None:
            raise ValueError(f"{self.path}: written after close")
        self._file.write(np.ascontiguousarray(block, dtype="<f8").tobytes())
        self.rows += len(block)

    def close(self) -> None:
        """Write the row count into the header and close (again: nothing)."""
        if self._file is None:
            return
        self._file.seek(0)
        self._file.write(_npy_header(self.rows))
        self._file.close()
        self._file = None

    def __enter__(self) -> "NpyLogWriter":
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
