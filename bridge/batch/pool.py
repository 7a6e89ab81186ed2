"""The local pool: ``--workers`` processes started once and reused for every case.

Each worker is a spawned process (a fresh interpreter: no threads or locks forked
from the batch's) that imports the simulator once, so the kernels load once per
worker (AOT module, or numba's cache on the first flight), then flies case after case.
Each has its own pipe: the pool sends it one case at a time and it answers with the
case's result line (``bridge.batch.flight.fly_case``), so the pool always knows which
case a worker holds. ``multiprocessing.connection.wait`` watches the pipes and the
processes' sentinels together: a worker that dies (killed, out of memory, a crash in
native code) is replaced, and its case flown again once; lost a second time it is an
``error`` result, never dropped.

Workers ignore SIGINT between flights; a flight stopped by a signal returns no result
(bridge.batch.flight): on Ctrl-C the batch is stopping anyway, and a worker stopped by
a signal of its own flies the case again, then reports it as an error. ``close`` kills
the workers (SIGKILL: they hold no files, the batch writes every result) and joins
them, on every exit path of the batch. A worker whose
batch is gone sees its pipe closed and exits.
"""

import multiprocessing
import multiprocessing.connection
import signal
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from multiprocessing.process import BaseProcess
from typing import Any

from bridge.batch.flight import error_line, fly_case

CaseFlyer = Callable[[Mapping[str, Any]], dict[str, Any] | None]
ATTEMPTS = 2  # a case whose worker died is flown once more, then reported as an error
JOIN_TIMEOUT_S = 5.0  # wait this long for a killed worker to be reaped


def _worker(conn: multiprocessing.connection.Connection, fly: CaseFlyer) -> None:
    """A worker's loop: a case in, its result line out, until None or a closed pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the batch handles Ctrl-C
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(fly(task))


class LocalPool:
    """``workers`` processes flying cases (module docstring); use as a context manager."""

    def __init__(self, workers: int, fly: CaseFlyer = fly_case) -> None:
        """Start the workers (spawned, each importing the simulator once)."""
        if workers < 1:
            raise ValueError(f"--workers must be at least 1, got {workers}")
        self._context = multiprocessing.get_context("spawn")
        self._fly = fly
        self._workers: list[tuple[BaseProcess, multiprocessing.connection.Connection]] = []
        for _ in range(workers):
            self._workers.append(self._start_worker())

    def _start_worker(self) -> tuple[BaseProcess, multiprocessing.connection.Connection]:
        ours, theirs = self._context.Pipe()
        process = self._context.Process(target=_worker, args=(theirs, self._fly), daemon=True)
        process.start()
        theirs.close()
        return process, ours

    def __enter__(self) -> "LocalPool":
        """The pool."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Kill and join every worker."""
        self.close()

    def results(
        self, cases: Sequence[Mapping[str, Any]]
    ) -> Iterator[tuple[int, dict[str, Any] | None]]:
        """Fly ``cases``; yield (index, result line) as each finishes."""
        queue = deque(range(len(cases)))
        attempts = [0] * len(cases)
        holding: dict[int, int] = {}  # worker slot -> case index
        idle = list(range(len(self._workers)))
        while queue or holding:
            while idle and queue:
                slot, index = idle.pop(), queue.popleft()
                attempts[index] += 1
                holding[slot] = index
                self._workers[slot][1].send(dict(cases[index]))
            by_handle: dict[Any, tuple[int, str]] = {}
            for slot in holding:
                process, conn = self._workers[slot]
                by_handle[conn] = (slot, "result")
                by_handle[process.sentinel] = (slot, "died")
            for handle in multiprocessing.connection.wait(list(by_handle)):
                slot, what = by_handle[handle]
                if slot not in holding:
                    continue  # (its result and its death in one wait)
                process, conn = self._workers[slot]
                if what == "result":
                    try:
                        line = conn.recv()
                    except (EOFError, OSError):
                        continue  # dying: its sentinel says so next
                    index = holding.pop(slot)
                    idle.append(slot)
                    if line is None:  # a signal stopped the flight in the worker
                        if attempts[index] < ATTEMPTS:
                            queue.appendleft(index)
                            continue
                        line = error_line(cases[index], f"stopped by a signal {ATTEMPTS} times")
                    yield index, line
                    continue
                index = holding.pop(slot)
                process.join(JOIN_TIMEOUT_S)
                conn.close()
                self._workers[slot] = self._start_worker()
                idle.append(slot)
                if attempts[index] < ATTEMPTS:
                    queue.appendleft(index)
                else:
                    error = f"worker lost {ATTEMPTS} times (last exit code {process.exitcode})"
                    yield index, error_line(cases[index], error)

    def close(self) -> None:
        """Kill every worker and wait for it (safe to call twice)."""
        for process, conn in self._workers:
            conn.close()
            if process.is_alive():
                process.kill()
        for process, _ in self._workers:
            process.join(JOIN_TIMEOUT_S)
        self._workers = []
