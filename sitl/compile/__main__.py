"""``python -m sitl.aot build [--output-dir DIR]`` and ``python -m sitl.aot status``.

``build`` runs the build (sitl.compile.build) in a child process with the JIT on and an
empty numba cache, showing its progress, and leaves ``k_<digest>`` in the output
directory (default sitl/_aot), removing the modules of older sources there. Exit
status 0 built, 1 failed (the reason on stderr). ``status`` prints the mode this
process would run its kernels in.
"""

import argparse
import importlib.machinery
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from sitl.compile import jit

CHILD_COMMAND = "_build-child"


def _stale_modules(directory: Path, keep: Path) -> list[Path]:
    """Modules of other sources in ``directory`` (k_<digest> with another digest)."""
    stale = set()
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        stale |= {p for p in directory.glob(f"{jit.AOT_PREFIX}*{suffix}") if p != keep}
    return sorted(stale)


def build_child(output_dir: Path, console: Console) -> int:
    """The build itself (in a process with the JIT on); 0 built, 1 failed."""
    from sitl.compile import build, workload

    if jit.MODE != jit.MODE_JIT:
        print(f"sitl.aot: the build needs numba's JIT, this runs {jit.MODE}", file=sys.stderr)
        return 1
    start = time.perf_counter()
    name = jit.aot_module_name()
    with console.status("importing sitl") as status:
        modules, failed = build.import_all()
        console.print(f"imported {len(modules)} modules, {len(jit.KERNELS)} kernels")
        for module, error in failed.items():
            console.print(f"  [yellow]cannot import[/] {module}: {error}")

        def report(part: str, error: BaseException | None) -> None:
            elapsed = time.perf_counter() - start
            if error is None:
                console.print(f"  workload: {part} [green]ok[/] ({elapsed:.0f} s)")
            else:
                console.print(f"  workload: {part} [yellow]failed[/]: {error!r}")

        status.update("running the workload under numba's JIT (compiles every kernel)")
        workload.run_all(report)
        status.update("choosing the signatures")
        plan = build.plan()
        for kernel, reason in plan.left_out.items():
            console.print(f"  [yellow]no export[/] for {kernel}: {reason}")
        hinted = sum(export.origin == "type hints" for export in plan.exports)
        console.print(
            f"{len(plan.exports)} exports ({hinted} from type hints), "
            f"{len(plan.left_out)} kernels left as plain Python"
        )
        status.update(f"compiling {name} with numba.pycc")
        path = build.compile_module(plan, output_dir, name, failed)
    for old in _stale_modules(output_dir, path):
        old.unlink()
        old.with_name(old.name.split(".")[0] + ".json").unlink(missing_ok=True)
    (output_dir / jit.BUILD_FAILED_MARKER).unlink(missing_ok=True)
    console.print(f"built {path} in {time.perf_counter() - start:.0f} s")
    return 0


def build_in_child(output_dir: Path, quiet: bool = False) -> int:
    """Run the build in a child process (JIT on, an empty numba cache); its exit status."""
    with tempfile.TemporaryDirectory(prefix="sitl-aot-numba-") as cache:
        env = {**os.environ, "SITL_AOT": "0", "NUMBA_CACHE_DIR": cache}
        env.pop("NUMBA_DISABLE_JIT", None)
        command = [sys.executable, "-m", "sitl.aot", CHILD_COMMAND, "--output-dir", str(output_dir)]
        if quiet:
            command.append("--quiet")
        output = subprocess.DEVNULL if quiet else None
        return subprocess.run(command, env=env, stdout=output, check=False).returncode


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; see the module docstring."""
    parser = argparse.ArgumentParser(prog="python -m sitl.aot", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    for command in ("build", CHILD_COMMAND):
        sub = commands.add_parser(
            command, help="build the AOT module" if command == "build" else None
        )
        sub.add_argument("--output-dir", type=Path, default=jit.AOT_DIR, help="default: sitl/_aot")
        sub.add_argument("--quiet", action="store_true", help="no progress, only errors")
    commands.add_parser("status", help="how this process would run its kernels")
    args = parser.parse_args(argv)
    console = Console(stderr=True, soft_wrap=True, quiet=getattr(args, "quiet", False))
    if args.command == "status":
        print(f"sources {jit.source_digest()}; {jit.describe()}")
        return 0
    if args.command == CHILD_COMMAND:
        try:
            return build_child(args.output_dir.resolve(), console)
        except Exception as error:  # a compiler missing, a kernel pycc refuses: say which
            print(f"sitl.aot: the build failed: {error!r}", file=sys.stderr)
            return 1
    return build_in_child(args.output_dir.resolve(), args.quiet)


if __name__ == "__main__":
    sys.exit(main())
