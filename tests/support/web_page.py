"""The page of ``--web`` in a real browser: Debian's chromium driven by Playwright.

Playwright's own browser download cannot work here (no internet but the package
registries): its Python package drives /usr/bin/chromium (``.ci/system-deps``),
headless, sandbox off (root in CI), no GPU (WebGL on SwiftShader, so the 3D view
renders), no network beyond loopback, an empty profile. ``SitlProcess`` starts a
``sitl`` command and reads the page's URL from its output ("web page at URL").
Screenshots go to ``ARTEFACTS`` (out/web/, kept by CI; SITL_TEST_ARTEFACTS moves it).
"""

import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--enable-unsafe-swiftshader",  # WebGL without a GPU: the 3D view
]
ARTEFACTS = Path(os.environ.get("SITL_TEST_ARTEFACTS", Path(__file__).parents[2] / "out" / "web"))
VIEWPORT = {"width": 1280, "height": 800}
URL_LINE = re.compile(r"web page at (http://\S+/)")
SITL = [sys.executable, "-m", "bridge.cli"]


def open_browser(playwright, profile: Path):
    """A headless chromium context with an empty profile in ``profile``."""
    return playwright.chromium.launch_persistent_context(
        str(profile),
        executable_path=CHROMIUM,
        headless=True,
        args=CHROMIUM_ARGS,
        viewport=VIEWPORT,
    )


class PageErrors:
    """Every JavaScript error of a page: console errors and uncaught exceptions."""

    def __init__(self, page) -> None:
        self.errors: list[str] = []
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))


class SitlProcess:
    """A ``sitl`` command with ``--web 127.0.0.1:0``; its output lines in a queue."""

    def __init__(self, *args: str, cwd: Path) -> None:
        self.process = subprocess.Popen(
            [*SITL, *args],
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.output: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.output.append(line)
            self.lines.put(line)

    def url(self, timeout_s: float = 60.0) -> str:
        """The page's URL, as the process prints it."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            if (match := URL_LINE.search(line)) is not None:
                return match.group(1)
        raise AssertionError(f"no web page URL within {timeout_s} s: {''.join(self.output)}")

    def stop(self, timeout_s: float = 30.0) -> int:
        """SIGINT (as Ctrl-C), then the exit status; killed (its group) if it hangs."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            return self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            raise

    def wait(self, timeout_s: float) -> int:
        try:
            return self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            raise


def readout(page, key: str) -> str:
    """The raw value of the readout ``data-telemetry=key`` ("" when none yet)."""
    return page.locator(f'[data-telemetry="{key}"]').first.get_attribute("data-value") or ""


def number(page, key: str) -> float:
    return float(readout(page, key))


def wait_until(predicate, timeout_s: float, what: str, poll_s: float = 0.05):
    """Poll ``predicate`` until it is truthy (its value) or fail naming ``what``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"not within {timeout_s} s: {what}")


def readouts(page, keys: tuple[str, ...]) -> dict[str, float]:
    """Several readouts read at once (one evaluation: one frame's values)."""
    script = (
        "keys => Object.fromEntries(keys.map(k => [k, document.querySelector("
        '`[data-telemetry="${k}"]`).dataset.value]))'
    )
    values = page.evaluate(script, list(keys))
    return {k: float(v) for k, v in values.items()}
