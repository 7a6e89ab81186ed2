"""setuptools hook: build the AOT kernel module (sitl.aot) with the package.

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
import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

ROOT = Path(__file__).resolve().parent
FAILED_MARKER = "BUILD-FAILED.txt"  # read by sitl.compile.jit.describe (python -m sitl.aot status)


class BuildPyWithKernels(build_py):
    """build_py, then the AOT module (see the module docstring)."""

    def run(self) -> None:
        """Copy the sources as usual, then build the kernels next to them."""
        super().run()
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
