"""A real process whose output lines a test waits on, and whose stdin it may write.

``LineProcess(command)`` starts it (stdout and stderr merged, line-buffered text),
reads its output in a thread into ``lines``; ``wait_for(pattern, timeout_s,
since=index)`` returns the first matching line's regex match (AssertionError with
the whole output after the timeout or when the process has ended); ``mark()`` is
an index for ``since``; ``send(line)`` writes a line to its stdin (when started
with ``stdin=True``); ``stop()`` ends it (SIGTERM, then SIGKILL) and gives its exit
status, ``finish(timeout_s)`` first lets it end by itself. Timeouts guard against
hangs; they are not speed tests.
"""

import contextlib
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Mapping, Sequence

STOP_TIMEOUT_S = 30.0


class LineProcess:
    """A process and its output lines (module docstring)."""

    def __init__(
        self,
        command: Sequence[str],
        *,
        name: str,
        stdin: bool = False,
        env: Mapping[str, str] | None = None,
        cwd: str | None = None,
    ) -> None:
        """Start ``command``; ``name`` names it in errors."""
        self.name = name
        self.argv = list(command)
        self.started_s = time.monotonic()
        self.process = subprocess.Popen(
            self.argv,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
            cwd=cwd,
        )
        self.lines: list[str] = []
        self.times: list[float] = []  # wall time [s] since the start of each line
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, name=f"{name}-stdout", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            with self._changed:
                self.lines.append(line.rstrip("\n"))
                self.times.append(time.monotonic() - self.started_s)
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    def mark(self) -> int:
        """The index of the next line (for ``wait_for(since=...)``)."""
        with self._changed:
            return len(self.lines)

    def wait_for(self, pattern: str, timeout_s: float, since: int = 0) -> re.Match[str]:
        """The first line from ``since`` on matching ``pattern`` (module docstring)."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        seen = since
        with self._changed:
            while True:
                for line in self.lines[seen:]:
                    match = regex.search(line)
                    if match:
                        return match
                seen = max(seen, len(self.lines))
                left = deadline - time.monotonic()
                ended = self.process.poll() is not None and not self._reader.is_alive()
                if left <= 0 or ended:
                    break
                self._changed.wait(min(left, 0.5))
        raise AssertionError(
            f"{self.name} printed no line matching {pattern!r} within {timeout_s} s "
            f"(exit {self.process.poll()}); its output:\n{self.output()}"
        )

    def line_time(self, pattern: str, since: int = 0) -> float | None:
        """Wall time [s] since the start of the first line matching ``pattern`` (None: none)."""
        regex = re.compile(pattern)
        with self._changed:
            for line, t in zip(self.lines[since:], self.times[since:], strict=True):
                if regex.search(line):
                    return t
        return None

    def send(self, line: str) -> None:
        """Write ``line`` and a newline to its stdin."""
        assert self.process.stdin is not None, f"{self.name} was started without stdin"
        self.process.stdin.write(line + "\n")
        self.process.stdin.flush()

    def output(self) -> str:
        """Everything it printed so far."""
        with self._changed:
            return "\n".join(self.lines)

    def finish(self, timeout_s: float) -> int:
        """Wait up to ``timeout_s`` for it to end by itself, then ``stop()``; the exit status."""
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout_s)
        return self.stop()

    def stop(self, sig: int = signal.SIGTERM) -> int:
        """Send ``sig``, wait (SIGKILL after STOP_TIMEOUT_S), the exit status."""
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._reader.join(5.0)
        if self.process.stdin is not None:
            with contextlib.suppress(OSError):  # the pipe broke with the process
                self.process.stdin.close()
        return self.process.returncode
