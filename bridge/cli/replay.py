"""``sitl replay FILE.tlog --check | --gcs URL``: a recorded flight again (the CLI half).

    sitl replay FILE.tlog --check [--tolerance-m M]
        re-run the physics from the recorded start with the recorded controls and
        compare with the recorded truth: prints max and RMS deviations; exit 0
        within the tolerance, 1 beyond it (or when the replay cannot fly every step)
    sitl replay FILE.tlog --gcs URL [--speed N|max]
        stream the recorded flight to a ground station (udpout:HOST:PORT, tcp:...)
        at N x real time; exit 0 once sent
    sitl replay FILE.tlog --web [HOST:]PORT [--speed N]
        play it in the browser page (bridge/web/playback.py: play/pause, speed, seek)
        until Ctrl-C; exit 0

A file that is not a sitl tlog: a one-line error and exit 2.
"""

import argparse
import math
from typing import Any

from bridge.recording.format import DEFAULT_TOLERANCE_M  # (no pymavlink: the CLI starts fast)

EXIT_FAILED = 1


def _speed(text: str) -> float:
    """--speed N (> 0) or max (argparse type)."""
    if text.strip().lower() == "max":
        return math.inf
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 or max, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a number > 0 or max, got {text!r}")
    return value


def _tolerance(text: str) -> float:
    """--tolerance-m M (>= 0) (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"expected metres >= 0, got {text!r}")
    return value


def register(commands: Any) -> None:
    """Add ``sitl replay`` to the ``sitl`` subcommands (argparse subparsers)."""
    replay = commands.add_parser(
        "replay", help="check a recorded flight's physics, stream it, or play it in the page"
    )
    replay.add_argument("tlog", metavar="FILE.tlog", help="a tlog written by sitl fly --record")
    what = replay.add_mutually_exclusive_group(required=True)
    what.add_argument(
        "--check", action="store_true", help="re-run the physics and compare with the truth"
    )
    what.add_argument("--gcs", metavar="URL", help="stream to a ground station (udpout:H:P)")
    what.add_argument(
        "--web",
        metavar="[HOST:]PORT",
        help="play it in the page (play/pause, speed, seek) on HOST (default 127.0.0.1) port"
        " PORT (0: any free one) until Ctrl-C",
    )
    replay.add_argument(
        "--tolerance-m",
        type=_tolerance,
        default=DEFAULT_TOLERANCE_M,
        help=f"largest position deviation that passes [m] (default {DEFAULT_TOLERANCE_M:g})",
    )
    replay.add_argument(
        "--speed", type=_speed, default=1.0, help="N x real time, or max (default 1)"
    )
    replay.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``sitl replay`` from its parsed arguments; ValueError names a bad one."""
    from rich.console import Console  # lazily: the CLI starts fast
    from rich.progress import Progress

    from bridge.recording.reader import load_recording
    from bridge.recording.replay import check_replay, parse_gcs_url, stream_to_gcs

    if args.gcs is not None:
        parse_gcs_url(args.gcs)  # before reading the file
    if args.web is not None:
        from bridge.web.options import web_options

        web = web_options(args)
        assert web is not None
        if not math.isfinite(args.speed):  # (before reading the file)
            raise ValueError("--speed with --web must be a number (the page's clock), not max")
        from bridge.web.playback import serve_playback

        return serve_playback(load_recording(args.tlog), web.host, web.port, args.speed)
    recording = load_recording(args.tlog)
    console = Console(stderr=True)
    with Progress(console=console, transient=True, disable=not console.is_terminal) as progress:
        task = progress.add_task("replay", total=None)

        def advance(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        if args.gcs is not None:
            sent = stream_to_gcs(recording, args.gcs, args.speed, progress=advance)
            print(f"sitl: sent {sent} frames of {recording.path} to {args.gcs}")
            return 0
        result = check_replay(recording, progress=advance)
    for line in result.lines(args.tolerance_m):
        print(line)
    return 0 if result.passed(args.tolerance_m) else EXIT_FAILED
