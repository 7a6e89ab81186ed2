"""Stopping a runner on SIGINT (Ctrl-C) or SIGTERM: a flag the loop reads, never a kill.

Both runners (bridge.run.builtin, bridge.px4.run) hold ``stop_on_signals`` over their
whole run, from before the first link opens until the stats are printed: a signal
sets the ``StopFlag``, the loop ends after the step in which it came, every link is
closed, the recording flushed and the stats printed. A SIGINT after it raises
KeyboardInterrupt, the way out of a wait that does not end: the runners' ``finally``
blocks still close what they opened and the run exits EXIT_INTERRUPTED.
"""

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

EXIT_INTERRUPTED = 128 + signal.SIGINT  # 130: the shell's status for Ctrl-C
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopFlag:
    """Set by SIGINT / SIGTERM while a run is flying: the loop stops after the step."""

    def __init__(self) -> None:
        """Not set."""
        self.signal: int | None = None

    def __bool__(self) -> bool:
        """True once a signal arrived."""
        return self.signal is not None

    @property
    def name(self) -> str:
        """The signal that set the flag, as a user reads it ("" while not set)."""
        if self.signal is None:
            return ""
        if self.signal == signal.SIGINT:
            return "Ctrl-C (SIGINT)"
        return signal.Signals(self.signal).name

    def handle(self, signum: int, frame: FrameType | None) -> None:
        """The signal handler: note the first; a SIGINT after it interrupts at once."""
        if self.signal is None:
            self.signal = signum
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt


@contextmanager
def stop_on_signals(flag: StopFlag) -> Iterator[StopFlag]:
    """SIGINT and SIGTERM set ``flag`` instead of killing (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = {s: signal.signal(s, flag.handle) for s in STOP_SIGNALS}
    try:
        yield flag
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
