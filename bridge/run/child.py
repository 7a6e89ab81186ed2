"""An autopilot started by the simulator: its own session, working folder and log file.

``sitl fly --ardupilot BIN`` (and ``--px4 BUILD_DIR``) start the autopilot as a child
process in a new session (``start_new_session``: its own process group, no terminal
signals of ours), in a working folder of its own (it writes its parameters, logs and
eeprom there) with its stdout and stderr in a log file. ``stop`` ends the whole
process group, whatever the autopilot started: SIGTERM, then SIGKILL after
STOP_WAIT_S. A ``ChildProcess`` is a context manager: leaving it stops the group on
every path (an exception, a signal of ours, the end of the run).
"""

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

STOP_WAIT_S = 5.0  # after SIGTERM, the group has this long [s] before SIGKILL
TAIL_LINES = 8


class ChildProcess:
    """One autopilot process group (see the module docstring)."""

    def __init__(
        self,
        argv: Sequence[str],
        cwd: Path,
        log_path: Path,
        env: Mapping[str, str] | None = None,
        nice: int = 0,
    ) -> None:
        """Start ``argv`` in ``cwd`` (created), output to ``log_path``, ``nice`` added."""
        cwd.mkdir(parents=True, exist_ok=True)
        self.argv = list(argv)
        self.log_path = log_path
        self._log = open(log_path, "wb")  # noqa: SIM115 (closed by stop)
        preexec = (lambda: os.nice(nice)) if nice else None
        try:
            self.proc = subprocess.Popen(
                self.argv,
                cwd=cwd,
                env=None if env is None else dict(env),
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=preexec,
            )
        except OSError:
            self._log.close()
            raise
        self.pgid = self.proc.pid  # (a new session: the group is the leader's pid)

    @property
    def alive(self) -> bool:
        """True while the autopilot's main process runs."""
        return self.proc.poll() is None

    def stop(self, wait_s: float = STOP_WAIT_S) -> int | None:
        """End the whole process group (SIGTERM, then SIGKILL); the main process's status."""
        for signum in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.pgid, signum)
            except ProcessLookupError:
                break  # (the group is gone)
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline and _group_exists(self.pgid):
                if self.proc.poll() is None:
                    with contextlib.suppress(subprocess.TimeoutExpired):
                        self.proc.wait(timeout=0.05)
                else:
                    time.sleep(0.05)  # (the leader is reaped; others of the group remain)
            if not _group_exists(self.pgid):
                break
        if self.proc.poll() is None:
            self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def tail(self, lines: int = TAIL_LINES) -> list[str]:
        """The last lines of the autopilot's log."""
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return []
        return text.splitlines()[-lines:]

    def __enter__(self) -> "ChildProcess":
        """The running child."""
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Stop the group."""
        self.stop()


def _group_exists(pgid: int) -> bool:
    """True while any process of group ``pgid`` exists (signal 0: no signal sent)."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
