"""The page's own logic under Vitest (web/src/*.test.ts), and its TypeScript type-checked.

``npx vitest run`` in web/ with the modules ``npm ci`` installed from the lock file (at
``pip install``, setup.py; here again when they are missing).
"""

import os
import re
import shutil
import subprocess
from pathlib import Path

WEB = Path(__file__).parents[2] / "web"
TIMEOUT_S = 300.0


def installed(npm: str) -> None:
    """The page's modules, from the lock file, when they are missing."""
    if not (WEB / "node_modules" / ".bin" / "tsc").exists():
        subprocess.run([npm, "ci", "--no-audit", "--no-fund"], cwd=WEB, check=True,
                       timeout=TIMEOUT_S)  # fmt: skip


def test_the_pages_logic_passes_its_vitest_tests():
    npm, npx = shutil.which("npm"), shutil.which("npx")
    assert npm and npx, "node and npm are needed (.ci/system-deps installs them)"
    installed(npm)
    done = subprocess.run(
        [npx, "vitest", "run", "--reporter=verbose"],
        cwd=WEB,
        env={**os.environ, "NO_COLOR": "1", "CI": "1"},
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    passed = re.search(r"Tests\s+(\d+) passed", done.stdout)
    assert passed is not None and int(passed.group(1)) >= 8, done.stdout  # (none skipped)


def test_the_page_type_checks_under_strict_typescript():
    npm, npx = shutil.which("npm"), shutil.which("npx")
    assert npm and npx, "node and npm are needed (.ci/system-deps installs them)"
    installed(npm)
    done = subprocess.run(
        [npx, "tsc", "--noEmit", "-p", "."],
        cwd=WEB,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert done.returncode == 0, done.stdout + done.stderr
