"""A batch from start to end: which cases, on which backend, the results as they come.

``run_batch(cases, options)``: the cases the filter keeps and --resume has not
already flown go to the backend (the local pool, or Ray); each result line is
written to DIR/results.jsonl as it arrives and counted on the progress bar (cases
done, passed, failed, ETA, flights per minute; plain lines without a terminal). With
--fail-fast the first failed or error case stops the batch. Ctrl-C (or SIGTERM)
stops it cleanly: the backend is closed (the workers killed, Ray's tasks cancelled),
the finished cases are kept, and the report is written of what finished. At the end:
junit.xml, the table and the plots of every result in the file (the resumed ones too).

Exit status: 0 every expectation held in every case, 1 a case failed or raised, 130
interrupted (the results so far are written); a bad suite is 2 (bridge.cli.batch).
"""

import os
import signal
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO, Any, Protocol

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from bridge.batch.cases import Case
from bridge.batch.flight import PASSED
from bridge.batch.junit import write_junit
from bridge.batch.plots import write_plots
from bridge.batch.pool import CaseFlyer, LocalPool
from bridge.batch.results import RESULTS_FILE, ResultsWriter, read_results
from bridge.batch.table import batch_table, counts
from bridge.run.stop import EXIT_INTERRUPTED

EXIT_PASSED, EXIT_FAILED = 0, 1
PLAIN_EVERY_S = 10.0  # without a terminal: a progress line at most this often [s]
SECONDS_PER_MINUTE = 60.0
LOG_WIDTH = 160  # columns of the printed table without a terminal


class Backend(Protocol):
    """Flies cases: the local pool or Ray (a context manager that stops what it started)."""

    def results(
        self, cases: Sequence[dict[str, Any]]
    ) -> Iterator[tuple[int, dict[str, Any] | None]]:
        """Yield (index, result line) as each case finishes."""
        ...

    def close(self) -> None:
        """Stop the workers."""
        ...

    def __enter__(self) -> "Backend":
        """The backend."""
        ...

    def __exit__(self, *exc: object) -> None:
        """``close``."""
        ...


@dataclass(frozen=True)
class BatchOptions:
    """How to run a batch (``sitl batch``'s options)."""

    out_dir: str
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    ray: str | None = None  # None: the local pool; "local", "auto" or "ray://HOST:PORT"
    junit: str | None = None  # default: DIR/junit.xml
    filter: str | None = None
    fail_fast: bool = False
    resume: bool = False
    plots: bool = True
    progress: bool | None = None  # None: a bar on a terminal, plain lines otherwise


@dataclass
class BatchOutcome:
    """What a batch did: the exit status, every result line (resumed ones too)."""

    exit_status: int
    results: list[dict[str, Any]]
    flown: int
    skipped: int
    interrupted: bool


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt (as Ctrl-C) while the batch runs (main thread)."""

    def handle(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handle)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def open_backend(options: BatchOptions, cases: int, fly: CaseFlyer | None = None) -> Backend:
    """The local pool (no more workers than ``cases``), or Ray (RayMissingError without it)."""
    if options.ray is None:
        workers = max(1, min(options.workers, cases))
        return LocalPool(workers, fly) if fly else LocalPool(workers)
    from bridge.batch.ray_backend import RayRunner

    if fly is not None:
        return RayRunner(options.ray, options.workers, fly)
    return RayRunner(options.ray, options.workers)


def select(cases: Sequence[Case], options: BatchOptions) -> tuple[list[Case], int]:
    """The cases to fly, and how many --resume skipped.

    The filter's cases, less those already in DIR/results.jsonl on --resume.
    """
    chosen = [c for c in cases if not options.filter or options.filter in c.name]
    if not options.resume:
        return chosen, 0
    done = {line["name"] for line in read_results(Path(options.out_dir) / RESULTS_FILE)}
    left = [c for c in chosen if c.name not in done]
    return left, len(chosen) - len(left)


def run_batch(
    cases: Sequence[Case],
    options: BatchOptions,
    out: IO[str] | None = None,
    fly: CaseFlyer | None = None,
) -> BatchOutcome:
    """Fly a batch (module docstring); ``fly`` replaces the case flyer (tests)."""
    console = Console(file=out, highlight=False, force_terminal=True if options.progress else None)
    if not console.is_terminal:  # a CI log: the table's names uncut
        console = Console(file=out, highlight=False, width=LOG_WIDTH)
    todo, skipped = select(cases, options)
    if skipped:
        console.print(
            f"sitl batch: {skipped} cases already in {options.out_dir}: skipped", markup=False
        )
    writer = ResultsWriter(options.out_dir, append=options.resume)
    flown, bad, interrupted = 0, 0, False
    live = options.progress if options.progress is not None else console.is_terminal
    progress = Progress(
        TextColumn("[bold]sitl batch"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[passed]} passed, {task.fields[failed]} failed"),
        TextColumn("{task.fields[rate]:.1f} flights/min"),
        TimeRemainingColumn(),
        console=console,
        disable=not live,
    )
    start = time.perf_counter()
    last_plain = start
    try:
        with _sigterm_as_interrupt(), progress:
            task = progress.add_task("cases", total=len(todo), passed=0, failed=0, rate=0.0)
            if todo:
                with open_backend(options, len(todo), fly) as backend:
                    for _, line in backend.results([c.to_json() for c in todo]):
                        if line is None:
                            continue  # stopped by a signal: not a result
                        writer.write(line)
                        flown += 1
                        bad += line["status"] != PASSED
                        elapsed = time.perf_counter() - start
                        rate = flown * SECONDS_PER_MINUTE / elapsed if elapsed > 0 else 0.0
                        progress.update(task, advance=1, passed=flown - bad, failed=bad, rate=rate)
                        now = time.perf_counter()
                        if not live and (now - last_plain >= PLAIN_EVERY_S or flown == len(todo)):
                            last_plain = now
                            console.print(
                                f"sitl batch: {flown}/{len(todo)} done, {flown - bad} passed,"
                                f" {bad} failed, {rate:.1f} flights/min",
                                markup=False,
                            )
                        if options.fail_fast and bad:
                            console.print(
                                f"sitl batch: --fail-fast: {line['name']} {line['status']}",
                                markup=False,
                            )
                            break
    except KeyboardInterrupt:
        interrupted = True
        console.print("sitl batch: interrupted: the finished cases are kept", markup=False)
    finally:
        writer.close()
    results = read_results(writer.path)
    junit = options.junit or str(Path(options.out_dir) / "junit.xml")
    write_junit(junit, results)
    console.print(batch_table(results, "sitl batch"))
    if options.plots and results:
        written = write_plots(results, options.out_dir)
        console.print(
            f"sitl batch: plots {', '.join(p.name for p in written)} in {options.out_dir}",
            markup=False,
        )
    console.print(f"sitl batch: results in {writer.path}, JUnit in {junit}", markup=False)
    n = counts(results)
    if interrupted:
        status = EXIT_INTERRUPTED
    else:
        status = EXIT_PASSED if n["failed"] == 0 and n["error"] == 0 else EXIT_FAILED
    return BatchOutcome(status, results, flown, skipped, interrupted)
