"""setuptools hooks: build the web page (web/ -> bridge/web/static) and the AOT kernel module.

The page (``sitl fly --web``): when bridge/web/static/index.html is missing or older
than web/'s sources, ``npm ci && npm run build`` in web/ (Vite; the npm registry's
packages pinned by web/package-lock.json) writes it into the source tree, and it is
copied with the package (so the wheel ships it; editable installs serve it in place).
Without node/npm (.ci/system-deps installs them) the install goes on and says so; the
page then answers 503 naming the fix. ``SITL_WEB_BUILD=0`` skips it.

The kernels:
``pip install .`` and ``pip install -e .`` run ``python -m sitl.aot build`` after
build_py: into the build tree (so it ships in the wheel, next to the very sources
it was built from) or, editable, into the source tree's sitl/_aot. A failed build
(no C compiler, a kernel numba.pycc refuses) does not fail the install: the package
then runs on numba's JIT, and says so once: on the install's output (shown by
``pip install -v``) and in sitl/_aot/BUILD-FAILED.txt, which ``python -m sitl.aot
status`` prints. ``SITL_AOT_BUILD=0`` skips it.
Everything else is in pyproject.toml.
"""

import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

ROOT = Path(__file__).resolve().parent
FAILED_MARKER = "BUILD-FAILED.txt"  # read by sitl.compile.jit.describe (python -m sitl.aot status)


WEB_SOURCES = ROOT / "web"
WEB_STATIC = ROOT / "bridge" / "web" / "static"


def _page_is_current() -> bool:
    """The built page exists and is newer than every source of it."""
    index = WEB_STATIC / "index.html"
    if not index.is_file():
        return False
    built = index.stat().st_mtime
    sources = [WEB_SOURCES / name for name in ("index.html", "package-lock.json", "vite.config.ts")]
    sources += list((WEB_SOURCES / "src").rglob("*"))
    return all(not p.exists() or p.stat().st_mtime <= built for p in sources)


def build_page(announce: Callable[..., object]) -> None:
    """``npm ci && npm run build`` in web/ when the page is missing or stale (docstring)."""
    if os.environ.get("SITL_WEB_BUILD", "1").strip() == "0" or not WEB_SOURCES.is_dir():
        return
    if _page_is_current():
        return
    npm = shutil.which("npm")
    if npm is None:
        print(
            "sitl-bridge: WARNING: npm not found: the web page (sitl fly --web) is not built"
            " (install nodejs and npm, then pip install again)",
            file=sys.stderr,
        )
        return
    for command in ([npm, "ci", "--no-audit", "--no-fund"], [npm, "run", "build"]):
        announce(f"sitl-bridge: {' '.join(command[1:])} in web/", level=2)
        done = subprocess.run(command, cwd=WEB_SOURCES, check=False)
        if done.returncode != 0:
            print(
                f"sitl-bridge: WARNING: {' '.join(command[1:])} failed in web/: the web page"
                " (sitl fly --web) is not built",
                file=sys.stderr,
            )
            return


class BuildPyWithKernels(build_py):
    """The page, build_py, then the AOT module (see the module docstring)."""

    def run(self) -> None:
        """Build the page, copy the sources as usual, then build the kernels next to them."""
        build_page(self.announce)
        super().run()
        editable = getattr(self, "editable_mode", False)
        if not editable and WEB_STATIC.is_dir():
            shutil.copytree(
                WEB_STATIC, Path(self.build_lib) / "bridge" / "web" / "static", dirs_exist_ok=True
            )
        if os.environ.get("SITL_AOT_BUILD", "1").strip() == "0":
            self.announce("sitl-bridge: SITL_AOT_BUILD=0: no AOT kernel module", level=2)
            return
        editable = getattr(self, "editable_mode", False)
        tree = ROOT if editable else Path(self.build_lib).resolve()
        output = tree / "sitl" / "_aot"
        path = [str(tree), *filter(None, [os.environ.get("PYTHONPATH")])]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(path)}
        command = [sys.executable, "-m", "sitl.aot", "build", "--output-dir", str(output)]
        try:
            done = subprocess.run(
                command, cwd=tree, env=env, stderr=subprocess.PIPE, text=True, check=False
            )
        except OSError as error:
            status, reason = 1, str(error)
        else:
            sys.stderr.write(done.stderr)  # the build's progress and its errors
            failure = [line for line in done.stderr.splitlines() if "failed" in line]
            status, reason = done.returncode, (failure or [f"exit status {done.returncode}"])[-1]
        marker = output / FAILED_MARKER
        if status == 0:
            marker.unlink(missing_ok=True)
            return
        message = (
            f"sitl-bridge: WARNING: the AOT kernel module was not built ({reason}): "
            "the package runs on numba's JIT (build it later: python -m sitl.aot build)"
        )
        print(message, file=sys.stderr)
        output.mkdir(parents=True, exist_ok=True)
        marker.write_text(message + "\n")


class BinaryDistribution(Distribution):
    """A wheel tagged for this platform and Python: it holds a compiled module."""

    def has_ext_modules(self) -> bool:
        """The AOT module is a compiled extension."""
        return True


setup(cmdclass={"build_py": BuildPyWithKernels}, distclass=BinaryDistribution)
