"""``sitl report FILE.tlog -o DIR``: plots, a KML track and summary.json (the CLI half).

    sitl report FILE.tlog -o DIR

writes ground_track.png, altitude.png, airspeed.png, attitude.png, controls.png,
track.kml, summary.json and web_page.sh (the flight in the browser page: sitl replay
--web) into DIR (bridge/recording/report.py). A file that is not a sitl
recording: a one-line error and exit 2.
"""

import argparse
from typing import Any


def register(commands: Any) -> None:
    """Add ``sitl report`` to the ``sitl`` subcommands (argparse subparsers)."""
    report = commands.add_parser("report", help="plots, KML and a summary of a recorded flight")
    report.add_argument("tlog", metavar="FILE.tlog", help="a tlog written by sitl fly --record")
    report.add_argument("-o", "--output", metavar="DIR", required=True, help="output directory")
    report.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``sitl report`` from its parsed arguments; ValueError names a bad one."""
    from bridge.recording.reader import load_recording
    from bridge.recording.report import write_report

    recording = load_recording(args.tlog)
    try:
        written = write_report(recording, args.output)
    except OSError as error:
        raise ValueError(f"cannot write the report to {args.output}: {error}") from None
    for path in written:
        print(path)
    return 0
