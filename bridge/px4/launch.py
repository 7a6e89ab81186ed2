"""``sitl fly --autopilot px4 --px4 BUILD_DIR [--mission FILE]``: PX4 SITL started by us.

The PX4 half of bridge.run.launched (ArduPilot's is bridge.ardupilot.launch):

1. the simulator's TCP server listens on 4560 + N (bridge.px4.run), then PX4 is
   started as a child in its own session and working folder (bridge.run.child),
   its output in ``px4.log``: ``BUILD_DIR/bin/px4 -d -i N -w WORKDIR
   BUILD_DIR/etc`` with ``PX4_SYS_AUTOSTART=1030`` (airframe "Plane SITL"),
   ``PX4_SIM_HOST_ADDR=127.0.0.1`` and ``PX4_SIM_SPEED_FACTOR`` our ``--speed``;
   ``-w`` a fresh folder, so that nothing of an earlier run (parameters, dataman)
   is kept;
2. with ``--mission``: the world starts at the mission's home heading for its first
   item, and bridge.px4.mission_link sets the profile's parameter file
   (missions/px4/<profile>.params) over MAVLink after boot, waits for "Ready for
   takeoff" and a real position, uploads the mission and runs PX4's known sequence
   (MANUAL for a moment, TAKEOFF, arm, the mission start repeated until accepted);
3. it ends and reports as the built-in main job does (bridge.run.launched), and
   PX4's whole process group is stopped on every way out.

Without ``--mission`` PX4 is served: its own MAVLink ports are the ground stations'
(UDP 14550 for a GCS, 14540 + N for SDKs: docs/PROTOCOL.md section 1).
"""

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

from rich.console import Console

from bridge.px4.link import BASE_PORT, Px4Link
from bridge.px4.mission_link import Px4MissionDriver
from bridge.px4.run import FlyRequest, fly, request_from_args
from bridge.run.child import ChildProcess
from bridge.run.launched import Launched, Start, run_launched, with_mission
from bridge.run.summary import expected_items
from sitl.autopilot.mission.executor import MissionItem
from sitl.geodesy import LocalFrame

PARAMS_DIR = Path(__file__).resolve().parents[2] / "missions" / "px4"
AIRFRAME = "1030"  # "Plane SITL" (docs/PROTOCOL.md section 1)
SDK_BASE_PORT = 14540  # PX4's offboard link sends to 14540 + N
READY_TIMEOUT_S = 240.0  # wall time [s] to boot, take the parameters and pass preflight
NICE = 10


def params_file(profile: str) -> Path:
    """The profile's PX4 parameter file (ValueError if the repository has none)."""
    path = PARAMS_DIR / f"{profile}.params"
    if not path.is_file():
        raise ValueError(f"no PX4 parameters for {profile!r} ({path} missing)")
    return path


def _start(
    request: FlyRequest,
    build: Path,
    instance: int,
    items: tuple[MissionItem, ...],
    params: Path,
    workdir: Path,
) -> Start:
    """The launcher's ``start``: PX4 connecting to the listening link, and its driver."""

    def start(link: Px4Link) -> tuple[ChildProcess, Px4MissionDriver | None]:
        env = dict(
            os.environ,
            PX4_SYS_AUTOSTART=AIRFRAME,
            PX4_SIM_HOST_ADDR="127.0.0.1",
            PX4_SIM_SPEED_FACTOR=f"{request.speed:g}" if math.isfinite(request.speed) else "1",
        )
        env.pop("PX4_SIMULATOR", None)
        argv = [
            str(build / "bin" / "px4"), "-d", "-i", str(instance), "-w", str(workdir / "rootfs"),
            str(build / "etc"),
        ]  # fmt: skip
        child = ChildProcess(argv, workdir / "rootfs", workdir / "px4.log", env=env, nice=NICE)
        url = f"udpin:127.0.0.1:{SDK_BASE_PORT + instance}"
        if not items:
            print(f"sitl: PX4's MAVLink: UDP 14550 (GCS), {url} (SDK)", flush=True)
            return child, None
        home = LocalFrame(request.lat_deg, request.lon_deg, request.field_elevation_m)
        driver = Px4MissionDriver(
            url, items, home, expected_items(items), READY_TIMEOUT_S, params=params
        )
        return child, driver

    return start


def launch_from_args(args: argparse.Namespace) -> int:
    """``sitl fly --autopilot px4 --px4 BUILD_DIR`` from parsed arguments."""
    build = Path(args.px4).resolve()
    if not (build / "bin" / "px4").is_file() or not (build / "etc").is_dir():
        raise ValueError(f"--px4 {build}: not a PX4 SITL build folder (bin/px4 and etc/)")
    if args.port is not None and args.port != BASE_PORT + args.instance:
        raise ValueError("--px4 connects PX4 instance N to 4560 + N: use --instance, not --port")
    run = request_from_args(args)
    run, items, mission_path = with_mission(run, args.mission)
    params = params_file(run.aircraft.name)
    launched = Launched(
        name="PX4",
        home=LocalFrame(run.lat_deg, run.lon_deg, run.field_elevation_m),
        items=items,
        mission=mission_path,
        aircraft=run.aircraft.name,
        seed=run.seed,
        air_start=run.air_start,
        summary=None if args.summary is None else Path(args.summary),
        settings={"autopilot": "px4", "build": str(build), "params": str(params)},
    )
    workroot = Path(args.record).resolve().parent / "px4" if args.record else None
    with tempfile.TemporaryDirectory(prefix="sitl-px4-") as tmp:
        workdir = workroot or Path(tmp)
        return run_launched(
            launched,
            _start(run, build, args.instance, items, params, workdir),
            lambda stop, hooks: fly(run, sys.stdout, stop, hooks),
            Console(highlight=False),
        )
