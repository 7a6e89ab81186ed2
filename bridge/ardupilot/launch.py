"""``sitl fly --autopilot ardupilot --ardupilot BIN [--mission FILE]``: ArduPlane started by us.

One command flies a mission on a real ArduPlane SITL:

1. the JSON link is bound (bridge.ardupilot.run), then ArduPlane is started as a
   child in its own session and working folder (bridge.run.child), its output in
   ``arduplane.log`` next to the recording (or in a temporary folder): ``BIN --model
   JSON:127.0.0.1 --sim-port-out PORT --defaults missions/ardupilot/<profile>.parm
   -O lat,lon,alt,heading -I N --serial0 tcp:0 -w --speedup S`` (the profile's
   parameter file is its defaults: complete on its own; ``-w`` forgets whatever an
   earlier run stored; the home is ours, so that both agree on the origin);
2. with ``--mission``: the world starts at the mission's home heading for its first
   item (as the built-in main job does), and bridge.ardupilot.mission_link waits for
   ArduPilot's readiness, uploads the mission, sets AUTO and arms;
3. the lockstep runs until every NAV item with a position was reached (ArduPilot's
   MISSION_ITEM_REACHED, and our own closest approach within REACH_TOLERANCE_M of
   each waypoint), ``--duration``, a crash, a signal, or ArduPilot gone; the progress
   line and the summary table are the built-in main job's (bridge.run.progress,
   bridge.run.summary), and so are ``--summary`` and the exit statuses;
4. on every way out ArduPlane's whole process group is stopped.

Without ``--mission`` ArduPlane is simply served: ground stations connect to its
own MAVLink ports (TCP 5760 + 10 N, docs/PROTOCOL.md section 6) until a signal or
``--duration``.
"""

import argparse
import math
import os
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from rich.console import Console

from bridge.ardupilot.link import INSTANCE_PORT_STEP, ArduPilotLink
from bridge.ardupilot.mission_link import MissionDriver
from bridge.ardupilot.parm import params_file
from bridge.ardupilot.run import ArduPilotRequest, fly, request_from_args
from bridge.run.child import ChildProcess
from bridge.run.launched import Launched, Start, run_launched, with_mission
from bridge.run.summary import expected_items
from sitl.autopilot.mission.executor import MissionItem
from sitl.geodesy import LocalFrame

MAVLINK_BASE_PORT = 5760  # ArduPilot SITL's SERIAL0 (TCP), + 10 per instance
READY_TIMEOUT_S = 180.0  # wall time [s] for ArduPilot to boot, align and pass its checks
NICE = 10  # the autopilot runs niced: the simulator answers first


@dataclass(frozen=True)
class LaunchRequest:
    """``sitl fly --autopilot ardupilot --ardupilot BIN``, validated."""

    run: ArduPilotRequest
    binary: Path
    params: Path
    instance: int = 0
    mission: Path | None = None
    items: tuple[MissionItem, ...] = ()
    summary: Path | None = None
    speedup: float = 1.0  # ArduPilot's --speedup (its pacing)
    workdir: Path | None = None  # None: a temporary folder

    @property
    def mavlink_url(self) -> str:
        """ArduPilot's SERIAL0, as pymavlink names it."""
        return f"tcp:127.0.0.1:{MAVLINK_BASE_PORT + INSTANCE_PORT_STEP * self.instance}"


def _start(request: LaunchRequest, workdir: Path) -> Start:
    """The launcher's ``start``: ArduPlane pointed at the bound link, and its driver."""

    def start(link: ArduPilotLink) -> tuple[ChildProcess, MissionDriver | None]:
        r = request
        argv = [
            str(r.binary), "--model", "JSON:127.0.0.1", "--sim-port-out", str(link.port),
            "--defaults", str(r.params), "-O", r.run.home_argument(), "-I", str(r.instance),
            "--serial0", "tcp:0", "-w", "--speedup", f"{r.speedup:g}",
        ]  # fmt: skip
        child = ChildProcess(argv, workdir, workdir / "arduplane.log", nice=NICE)
        if not r.items:
            print(f"sitl: ArduPlane's MAVLink: {r.mavlink_url} (ground stations)", flush=True)
            return child, None
        home = LocalFrame(r.run.lat_deg, r.run.lon_deg, r.run.field_elevation_m)
        driver = MissionDriver(
            r.mavlink_url, r.items, home, expected_items(r.items), READY_TIMEOUT_S
        )
        return child, driver

    return start


def launch(request: LaunchRequest, console: Console | None = None) -> int:
    """Run the one-command flight (module docstring); the exit status."""
    r = request.run
    launched = Launched(
        name="ArduPilot",
        home=LocalFrame(r.lat_deg, r.lon_deg, r.field_elevation_m),
        items=request.items,
        mission=request.mission,
        aircraft=r.aircraft.name,
        seed=r.seed,
        air_start=r.air_start,
        summary=request.summary,
        settings={
            "autopilot": "ardupilot",
            "binary": str(request.binary),
            "params": str(request.params),
        },
    )
    with tempfile.TemporaryDirectory(prefix="sitl-ardupilot-") as tmp:
        workdir = request.workdir or Path(tmp)
        return run_launched(
            launched,
            _start(request, workdir),
            lambda stop, hooks: fly(r, sys.stdout, stop, hooks),
            console,
        )


def launch_from_args(args: argparse.Namespace) -> int:
    """``sitl fly --autopilot ardupilot --ardupilot BIN`` from parsed arguments."""
    binary = Path(args.ardupilot)
    if not (binary.is_file() and os.access(binary, os.X_OK)):
        raise ValueError(f"--ardupilot {binary}: not an executable file")
    args.speed = args.speed or "1"
    run = request_from_args(args)
    run, items, mission_path = with_mission(run, args.mission)
    speedup = run.speed if math.isfinite(run.speed) else MAX_SPEEDUP
    run = replace(run, speed=math.inf)  # ArduPilot paces (its --speedup)
    request = LaunchRequest(
        run=run,
        binary=binary.resolve(),
        params=params_file(run.aircraft.name),
        instance=args.instance,
        mission=mission_path,
        items=items,
        summary=None if args.summary is None else Path(args.summary),
        speedup=speedup,
        workdir=Path(args.record).resolve().parent / "ardupilot" if args.record else None,
    )
    return launch(request)


MAX_SPEEDUP = 100.0  # --speed max: ArduPilot's --speedup (it needs a number)
