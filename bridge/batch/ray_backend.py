"""``sitl batch --ray``: the same cases as Ray tasks, on an embedded Ray or a cluster.

``--ray`` alone starts an embedded local Ray (``ray.init(num_cpus=workers)``) and
stops it at the end; ``--ray auto`` joins the cluster this machine belongs to and
``--ray ray://HOST:10001`` one through the Ray client (the cluster's Python
environment needs sitl-bridge installed: README, "Batches on a Ray cluster"). Ray
is the optional extra ``sitl-bridge[ray]``; without it ``RayMissingError`` says how to
install it (exit status 2).

Each case is one task running ``bridge.batch.flight.fly_case``, which never raises
for a simulator exception (that is an ``error`` result). Ray reuses its worker
processes, so the kernels load once per worker, as in the local pool. A task whose
worker dies is retried once by Ray (``max_retries=1``); lost again, it is an
``error`` result naming Ray's error. Results stream back as they finish
(``ray.wait``, one at a time); on Ctrl-C or fail-fast the pending tasks are cancelled.
"""

import contextlib
import os
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from bridge.batch.flight import error_line, fly_case
from bridge.batch.pool import CaseFlyer

INSTALL_HINT = "Ray is not installed: pip install 'sitl-bridge[ray]' (or pip install ray)"
RETRIES = 1  # a task whose worker died is run once more
EMBEDDED = "local"  # --ray without an address
WORKER_NICENESS_ENV = "RAY_worker_niceness"  # read by the raylet when it starts
EMBEDDED_NICENESS = "0"


def start_embedded(workers: int) -> None:
    """``ray.init`` of an embedded local Ray with ``workers`` CPUs, its workers at niceness 0.

    Ray starts its worker processes at niceness 15 (``RAY_worker_niceness``) so that they
    never starve its own daemons; on a machine shared with other work that makes every
    flight wait for the others' processes (on this 2-core machine under a load of 2.5,
    64 cases took +50% of the local pool's time at 15, +2% at 0). The embedded Ray is
    the user's batch, as the pool is: its workers run at the usual priority. A cluster's
    own setting is left alone.
    """
    import ray

    os.environ.setdefault(WORKER_NICENESS_ENV, EMBEDDED_NICENESS)
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)


class RayMissingError(RuntimeError):
    """``--ray`` without Ray installed (exit status 2, with the install hint)."""


class RayRunner:
    """Cases as Ray tasks (module docstring); use as a context manager."""

    def __init__(self, address: str, workers: int, fly: CaseFlyer = fly_case) -> None:
        """Connect to (or start) Ray: ``address`` "local", "auto" or "ray://HOST:PORT"."""
        try:
            import ray
        except ImportError as error:
            raise RayMissingError(INSTALL_HINT) from error
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            if address == EMBEDDED:
                start_embedded(workers)
            else:
                ray.init(address=address, log_to_driver=False)
        self._remote = ray.remote(max_retries=RETRIES, num_cpus=1)(fly)
        self._pending: list[Any] = []

    def __enter__(self) -> "RayRunner":
        """The runner."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Cancel what is pending; stop Ray if this runner started it."""
        self.close()

    def results(
        self, cases: Sequence[Mapping[str, Any]]
    ) -> Iterator[tuple[int, dict[str, Any] | None]]:
        """Fly ``cases`` as tasks; yield (index, result line) as each finishes."""
        ray = self._ray
        index_of = {self._remote.remote(dict(case)): i for i, case in enumerate(cases)}
        self._pending = list(index_of)
        while self._pending:
            ready, self._pending = ray.wait(self._pending, num_returns=1)
            for ref in ready:
                index = index_of.pop(ref)
                try:
                    line = ray.get(ref)
                except (ray.exceptions.RayError, OSError) as error:
                    why = f"Ray task failed after {RETRIES} retry: {type(error).__name__}: {error}"
                    line = error_line(cases[index], why)
                if line is None:  # a signal stopped the flight on its node
                    line = error_line(cases[index], "stopped by a signal")
                yield index, line

    def close(self) -> None:
        """Cancel pending tasks (force: kill their workers); shut down an embedded Ray."""
        ray = self._ray
        for ref in self._pending:
            with contextlib.suppress(Exception):  # (already finished or gone)
                ray.cancel(ref, force=True)
        self._pending = []
        if self._started and ray.is_initialized():
            ray.shutdown()
            self._started = False
