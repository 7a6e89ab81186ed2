"""``sitl batch``: fly a scenario suite, on a local pool or on Ray (the CLI half).

    sitl batch SUITE.toml [SUITE.toml ...] [--workers N] [--ray [ADDRESS]] [--out DIR]
               [--junit FILE] [--filter TEXT] [--fail-fast] [--no-plots] [--progress]
    sitl batch --resume DIR [SUITE.toml ...] [...]

The suite format is missions/README.md's (bridge.batch.suite); the engine and its
outputs are bridge.batch.engine's. Exit status: 0 every expectation held, 1 a case
failed or raised, 2 a bad suite (named with its field) or bad options (``--ray``
without Ray installed), 130 interrupted (the finished cases are kept: --resume DIR).
"""

import argparse
import json
import os
from pathlib import Path
from typing import Any

from bridge.cli.arguments import positive_int

EXIT_USAGE = 2
BATCH_FILE = "batch.json"  # in DIR: the suites of the batch, for --resume DIR alone
DEFAULT_OUT = "batch-{name}"  # --out's default: in the current folder


def register(commands: Any) -> None:
    """Add ``sitl batch`` to the ``sitl`` subcommands (argparse subparsers)."""
    batch = commands.add_parser(
        "batch",
        help="fly a scenario suite (matrix, cases, expectations) on a local pool or Ray",
        epilog="exit status: 0 every expectation held, 1 a case failed or raised, 2 a bad"
        " suite or options, 130 interrupted (the finished cases are kept: --resume DIR)",
    )
    batch.add_argument("suites", nargs="*", metavar="SUITE.toml", help="suite files")
    batch.add_argument(
        "--workers",
        type=positive_int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="worker processes (default: the CPU count); with --ray, the embedded Ray's CPUs",
    )
    batch.add_argument(
        "--ray",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help="run the cases as Ray tasks: alone an embedded local Ray, or auto, or"
        " ray://HOST:10001 (pip install 'sitl-bridge[ray]')",
    )
    batch.add_argument("--out", metavar="DIR", help="results folder (default batch-SUITE)")
    batch.add_argument("--junit", metavar="FILE", help="JUnit XML (default DIR/junit.xml)")
    batch.add_argument("--filter", metavar="TEXT", help="only the cases whose name holds TEXT")
    batch.add_argument("--fail-fast", action="store_true", help="stop at the first failed case")
    batch.add_argument(
        "--resume", metavar="DIR", help="continue a batch in DIR: skip its finished cases"
    )
    batch.add_argument("--no-plots", action="store_true", help="no plots in DIR")
    batch.add_argument(
        "--progress", action="store_true", help="the progress bar even without a terminal"
    )
    batch.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``sitl batch`` from its parsed arguments; the exit status."""
    from bridge.batch.engine import BatchOptions, run_batch
    from bridge.batch.errors import SuiteError
    from bridge.batch.ray_backend import RayMissingError
    from bridge.batch.suite import load_suite

    suites = list(args.suites)
    out = args.out
    if args.resume:
        if out is not None and Path(out) != Path(args.resume):
            raise ValueError("--resume DIR writes to DIR: leave --out out")
        out = args.resume
        if not suites:
            saved = Path(args.resume) / BATCH_FILE
            if not saved.is_file():
                raise ValueError(f"--resume {args.resume}: no {BATCH_FILE} there; name the suites")
            suites = json.loads(saved.read_text(encoding="utf-8"))["suites"]
    if not suites:
        raise ValueError("name a suite file (sitl batch SUITE.toml)")
    try:
        loaded = [load_suite(path) for path in suites]
    except SuiteError as error:
        raise ValueError(f"bad suite: {error}") from error
    cases = [case for suite in loaded for case in suite.cases]
    names = [case.name for case in cases]
    if len(set(names)) != len(names):
        raise ValueError("bad suite: two suites have cases of the same name")
    if out is None:
        out = DEFAULT_OUT.format(name=loaded[0].name)
    Path(out).mkdir(parents=True, exist_ok=True)
    (Path(out) / BATCH_FILE).write_text(
        json.dumps({"suites": [str(Path(p).resolve()) for p in suites]}, indent=2) + "\n"
    )
    options = BatchOptions(
        out_dir=out,
        workers=args.workers,
        ray=args.ray,
        junit=args.junit,
        filter=args.filter,
        fail_fast=args.fail_fast,
        resume=bool(args.resume),
        plots=not args.no_plots,
        progress=True if args.progress else None,
    )
    try:
        return run_batch(cases, options).exit_status
    except RayMissingError as error:
        raise ValueError(str(error)) from error
