"""``sitl autopilot --connect tcp:HOST:PORT``: the built-in autopilot as PX4 (the CLI half).

    sitl autopilot --connect tcp:HOST:PORT [--aircraft c172] [--mission FILE] [--truth]
                   [--seed N] [--home LAT,LON,ALT] [--air-start] [--settle S]
                   [--summary FILE.json] [--log FILE.npy]
                   [--connect-timeout S] [--idle-timeout S]

Connects to ``sitl fly --autopilot px4`` (bridge.px4.autopilot_client) and flies the
mission on the sensors the simulator sends (``--truth``: on its ground truth). The
home: ``--home``, else the mission file's, else the first GPS fix. Without
``--mission`` it flies ``bridge.px4.autopilot_client.circuit`` (a closed triangle of
2.5 km legs, 300 m above the home). Until the estimator has a fix and ``--settle``
seconds of simulated time have passed, the autopilot holds the profile's trim
elevator and throttle; ``--air-start`` holds the trim the simulator's ``--air-start``
begins with instead (it needs the home: the simulator's field), so that the start
does not depend on how soon the first answer reaches the simulator. When the
simulator disconnects: one summary line on stdout and exit 0; no simulator in time or
no data for the idle timeout: exit 1.
"""

import argparse
import contextlib
import math
import sys
from pathlib import Path
from typing import Any

# sitl.autopilot.flight.loop.DEFAULT_SETTLE_S (not imported here: ``sitl --help`` stays light)
DEFAULT_SETTLE_S = 1.0


def register(commands: Any) -> None:
    """Add ``sitl autopilot`` to the ``sitl`` subcommands (argparse subparsers)."""
    ap = commands.add_parser(
        "autopilot", help="the built-in autopilot as PX4: connect to sitl fly --autopilot px4"
    )
    ap.add_argument("--connect", required=True, metavar="tcp:HOST:PORT", help="the simulator")
    ap.add_argument("--aircraft", default="c172", help="profile name (sitl aircraft list)")
    ap.add_argument("--mission", type=Path, help="a QGC .plan or WPL .waypoints file")
    ap.add_argument("--truth", action="store_true", help="fly on the simulator's ground truth")
    ap.add_argument("--seed", type=int, default=0, help="recorded with the run (no random draws)")
    ap.add_argument("--home", metavar="LAT,LON,ALT", help="home [deg, deg, m MSL]")
    ap.add_argument(
        "--air-start",
        action="store_true",
        help="hold the simulator's air-start trim until the autopilot flies (needs the home)",
    )
    ap.add_argument(
        "--settle",
        type=float,
        default=DEFAULT_SETTLE_S,
        help="hold the start controls this long [s simulated] while the estimator settles",
    )
    ap.add_argument("--summary", type=Path, help="write the run's summary here (JSON)")
    ap.add_argument(
        "--log", type=Path, help="stream the flight log here (.npy, C_* columns, every row)"
    )
    ap.add_argument(
        "--connect-timeout", type=float, default=60.0, help="wait for the simulator [s]"
    )
    ap.add_argument(
        "--idle-timeout", type=float, default=60.0, help="give up after no data this long [s]"
    )
    ap.set_defaults(run=run)


def parse_home(text: str) -> tuple[float, float, float]:
    """``LAT,LON,ALT`` -> (lat [deg], lon [deg], alt MSL [m]); ValueError names the fault."""
    parts = text.split(",")
    if len(parts) != 3:
        raise ValueError(f"--home must be LAT,LON,ALT, got {text!r}")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--home must be three numbers LAT,LON,ALT, got {text!r}") from None
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise ValueError(f"--home must be finite, got {text!r}")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ValueError(f"--home: latitude or longitude out of range in {text!r}")
    return lat, lon, alt


def run(args: argparse.Namespace) -> int:
    """Run ``sitl autopilot`` from its parsed arguments; ValueError names a bad one."""
    # lazily: pymavlink and the autopilot only for this command
    from bridge.px4.autopilot_client import (
        EXIT_FAILED,
        EXIT_OK,
        ClientConfig,
        ConnectError,
        IdleError,
        StalledError,
        air_start_controls,
        parse_connect,
        run_client,
    )
    from bridge.px4.client_report import print_line, summary_line, write_outputs
    from sitl.autopilot.flight.history import NpyLogWriter
    from sitl.autopilot.mission.files import load_mission
    from sitl.autopilot.params import params_for
    from sitl.geodesy import LocalFrame
    from sitl.profile.aircraft import load_aircraft

    host, port = parse_connect(args.connect)
    for name in ("connect_timeout", "idle_timeout"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"--{name.replace('_', '-')} must be > 0 s, got {value}")
    if not (math.isfinite(args.settle) and args.settle >= 0.0):
        raise ValueError(f"--settle must be >= 0 s, got {args.settle}")
    aircraft = load_aircraft(args.aircraft)
    try:
        params = params_for(aircraft.name)
    except KeyError as error:
        raise ValueError(str(error.args[0])) from None
    home = None if args.home is None else LocalFrame(*parse_home(args.home))
    mission = None
    if args.mission is not None:
        loaded = load_mission(args.mission)  # MissionFileError (a ValueError) names the line
        mission = loaded.items
        if home is None and loaded.home is not None:
            home = loaded.local_frame()
    hold = None
    if args.air_start:
        if home is None:
            raise ValueError("--air-start needs the home: --home or a mission file with one")
        hold = air_start_controls(aircraft, home)
    config = ClientConfig(
        aircraft=aircraft,
        mission=mission,
        home=home,
        use_truth=args.truth,
        params=params,
        settle_s=args.settle,
        hold=hold,
        seed=args.seed,
    )
    with contextlib.ExitStack() as files:
        log = None
        if args.log is not None:  # (streamed as it comes: a long flight's log is not kept)
            try:
                log = files.enter_context(NpyLogWriter(args.log))
            except OSError as error:
                raise ValueError(f"--log: cannot write {args.log}: {error.strerror}") from None
        print_line(f"sitl autopilot: connecting to tcp:{host}:{port}", sys.stdout)
        try:
            with _Progress() as progress:
                result = run_client(
                    config,
                    host,
                    port,
                    connect_timeout_s=args.connect_timeout,
                    idle_timeout_s=args.idle_timeout,
                    progress=progress.update,
                    log_sink=None if log is None else log.write,
                )
        except (ConnectError, IdleError, StalledError) as error:
            print(f"sitl autopilot: error: {error}", file=sys.stderr)
            return EXIT_FAILED
    write_outputs(result, args.summary)
    print_line(summary_line(result), sys.stdout)
    return EXIT_OK


class _Progress:
    """Simulated time flown, on stderr with rich (refreshed once a simulated second)."""

    def __enter__(self) -> "_Progress":
        from rich.console import Console
        from rich.progress import Progress, SpinnerColumn, TextColumn

        self._progress = Progress(
            SpinnerColumn(),
            TextColumn("autopilot: t = {task.completed:.0f} s simulated"),
            console=Console(stderr=True),
            transient=True,
        )
        self._progress.__enter__()
        self._task = self._progress.add_task("flying", total=None)
        self._shown_s = -1.0
        return self

    def update(self, time_s: float) -> None:
        """Show ``time_s`` [s] when a simulated second has passed."""
        if time_s - self._shown_s >= 1.0:
            self._shown_s = time_s
            self._progress.update(self._task, completed=time_s)

    def __exit__(self, *exc: object) -> None:
        self._progress.__exit__(None, None, None)
