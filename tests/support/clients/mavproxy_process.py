"""``mavproxy.py`` (pip MAVProxy 1.8) as a real process on a pipe, for the client tests.

``MavProxy(port, state_dir)`` starts it listening on udpin 127.0.0.1:``port`` with
its files (and $HOME) in ``state_dir``; ``command(text, expect)`` types a line and
waits for the first line after it matching ``expect``; ``quit()`` closes its stdin
(MAVProxy unloads its modules and exits) and gives its exit status.
"""

import contextlib
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from clients.line_process import LineProcess

MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent)) or shutil.which(
    "mavproxy.py"
)
MAVPROXY_EXIT_STATUS = 1  # mavproxy.py always ends with sys.exit(1) after a clean shutdown
STEP_TIMEOUT_S = 20.0  # wall: against hangs, not a speed test
EXIT_TIMEOUT_S = 15.0


class MavProxy(LineProcess):
    """``mavproxy.py`` on a pipe: ``command(text, expect)`` types and waits."""

    def __init__(self, port: int, state_dir: Path) -> None:
        """Start it listening on udpin 127.0.0.1:``port`` (its files in ``state_dir``)."""
        assert MAVPROXY is not None
        super().__init__(
            [
                sys.executable,
                MAVPROXY,
                f"--master=udpin:127.0.0.1:{port}",
                f"--state-basedir={state_dir}",
            ],
            name="mavproxy",
            stdin=True,
            env={"HOME": str(state_dir)},  # no ~/.mavinit.scr of whoever runs the test
            cwd=str(state_dir),
        )

    def command(self, text: str, expect: str, timeout_s: float = STEP_TIMEOUT_S) -> re.Match[str]:
        """Type ``text``; the first line after it matching ``expect``."""
        mark = self.mark()
        self.send(text)
        return self.wait_for(expect, timeout_s, since=mark)

    def quit(self) -> int:
        """End of its stdin: MAVProxy unloads its modules and exits; the exit status."""
        if self.process.poll() is None and self.process.stdin is not None:
            self.process.stdin.close()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(EXIT_TIMEOUT_S)
        return self.stop(signal.SIGTERM)
