"""Fly a mission file against any MAVLink vehicle on the network, with MAVSDK.

    python missions/scripts/fly_plan.py PLAN [--connect URL] [--timeout S]
                                        [--no-rtl] [--rtl-wait S]

PLAN is a QGC ``.plan`` or a ``QGC WPL 110`` file (read with
sitl.autopilot.mission.files). The script connects (default ``udpin://0.0.0.0:14540``,
where PX4 and ``sitl fly`` send to an SDK), waits for the vehicle's position and
home, uploads the mission as raw MISSION_ITEM_INTs (ArduPilot-type vehicles get
the home at seq 0, as they expect; PX4 none), arms, starts the mission, prints
each item as the vehicle reports it current, and when the last one is done
commands return to launch and waits until the vehicle is in RTL and near home.

Works the same against ``sitl fly`` (the built-in autopilot, identity ardupilot
or px4) and a PX4 SITL build. Uses the ``mavsdk`` package 4.x (its asyncio API,
which bundles the MAVSDK library). Exit status: 0 the mission was flown and the
vehicle returns home, 1 it was not (timeout, refusal: the line says why), 2 a bad
mission file.
"""

import argparse
import asyncio
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync, MissionRawError
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from mavsdk.autopilot import Autopilot

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # run from a checkout
from sitl.autopilot.mission.executor import Command
from sitl.autopilot.mission.files import load_mission
from sitl.autopilot.mission.mission_file import POSITION_COMMANDS, MissionFile, MissionFileError

DEFAULT_CONNECT = "udpin://0.0.0.0:14540"
DEFAULT_TIMEOUT_S = 1800.0  # wall-clock seconds for the whole flight
DEFAULT_RTL_WAIT_S = 600.0  # wall-clock seconds for the return after the mission
# MAVLink units: degE7 (MISSION_ITEM_INT x, y); frames and mission type (common.xml).
DEGE7 = 1e7
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MISSION_TYPE_MISSION = 0
# Back home: within this distance [m] of home (a loiter circle is up to 500 m).
HOME_RADIUS_M = 800.0
EARTH_RADIUS_M = 6_371_000.0  # mean radius, for distances of a few km
POLL_S = 0.5


START = time.monotonic()


def say(text: str) -> None:
    """One line on stdout at once, with the wall-clock seconds since the start."""
    print(f"fly_plan: {time.monotonic() - START:6.1f} s: {text}", flush=True)


def raw_items(mission: MissionFile, with_home: bool) -> list[RawItem]:
    """The mission as MISSION_ITEM_INTs; ``with_home``: the home first at seq 0.

    DO_JUMP targets (indexes into the items) become sequence numbers.
    """
    offset = 1 if with_home else 0
    out: list[RawItem] = []
    if with_home:
        assert mission.home is not None
        lat, lon, alt = mission.home
        out.append(
            RawItem(
                0, 0, int(Command.NAV_WAYPOINT), 0, 1, 0.0, 0.0, 0.0, 0.0,
                round(lat * DEGE7), round(lon * DEGE7), float(alt), MISSION_TYPE_MISSION,
            )
        )  # fmt: skip
    for index, item in enumerate(mission.items):
        positioned = item.command in POSITION_COMMANDS
        param1 = item.param1
        if item.command == Command.DO_JUMP:
            param1 = item.param1 + offset
        out.append(
            RawItem(
                index + offset,
                FRAME_GLOBAL_RELATIVE_ALT_INT if positioned else FRAME_MISSION,
                int(item.command),
                1 if index == 0 else 0,
                1,
                float(param1), float(item.param2), float(item.param3), float(item.param4),
                round(item.lat_deg * DEGE7) if positioned else 0,
                round(item.lon_deg * DEGE7) if positioned else 0,
                float(item.alt_m) if positioned else 0.0,
                MISSION_TYPE_MISSION,
            )
        )  # fmt: skip
    return out


def _known(lat_deg: float, lon_deg: float) -> bool:
    """A position has been reported: finite and not the 0, 0 of no fix."""
    return math.isfinite(lat_deg) and math.isfinite(lon_deg) and (lat_deg, lon_deg) != (0.0, 0.0)


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Ground distance [m] between two points [deg] (equirectangular; a few km)."""
    north = math.radians(lat2 - lat1) * EARTH_RADIUS_M
    east = math.radians(lon2 - lon1) * EARTH_RADIUS_M * math.cos(math.radians(lat1))
    return math.hypot(north, east)


async def fly(
    mission: MissionFile, connect: str, timeout_s: float, rtl: bool, rtl_wait_s: float
) -> int:
    """Connect, upload, arm, start, follow, RTL; the exit status."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(connect)
        say(f"waiting for a vehicle on {connect}")
        system = await mavsdk.first_autopilot(timeout_s=timeout_s)
        if system is None:
            say("no vehicle")
            return 1
        kind = await system.autopilot_type()
        say(f"vehicle {await system.get_system_id()} ({kind.name})")
        telemetry = TelemetryAsync(system)
        action = ActionAsync(system)
        mission_raw = MissionRawAsync(system)
        try:
            return await asyncio.wait_for(
                _fly(mission, kind, telemetry, action, mission_raw, rtl, rtl_wait_s), timeout_s
            )
        except TimeoutError:
            say(f"timeout after {timeout_s:.0f} s")
            return 1
        except (ActionError, MissionRawError) as error:
            say(f"refused: {error}")
            return 1
        finally:
            for plugin in (mission_raw, action, telemetry):
                plugin.destroy()


async def _fly(
    mission: MissionFile,
    kind: Autopilot,
    telemetry: TelemetryAsync,
    action: ActionAsync,
    mission_raw: MissionRawAsync,
    rtl: bool,
    rtl_wait_s: float,
) -> int:
    while True:  # polled: MAVSDK keeps the last value of each stream
        position = await telemetry.position()
        home = await telemetry.home()
        if _known(position.latitude_deg, position.longitude_deg) and _known(
            home.latitude_deg, home.longitude_deg
        ):
            break  # a fix and a home (NaN before the first message, 0, 0 before a fix)
        await asyncio.sleep(POLL_S)
    say(
        f"position {position.latitude_deg:.6f}, {position.longitude_deg:.6f}, "
        f"{position.relative_altitude_m:.0f} m above home at {home.latitude_deg:.6f}, "
        f"{home.longitude_deg:.6f}"
    )
    items = raw_items(mission, with_home=kind == Autopilot.ARDUPILOT)
    await mission_raw.upload_mission(items)
    offset = 1 if kind == Autopilot.ARDUPILOT else 0
    last = len(items) - 1
    say(f"uploaded {len(mission.items)} items")
    if await telemetry.armed():
        say("already armed (flying)")
    else:
        await action.arm()
        say("armed")
    await mission_raw.start_mission()
    say("mission started")
    rtl_item = last if mission.items[-1].command == Command.NAV_RETURN_TO_LAUNCH else None
    shown = -1
    while True:  # poll: mission progress, its end, and the mode
        progress = await mission_raw.mission_progress()
        if progress.current != shown:
            shown = progress.current
            say(f"item {shown - offset} of {len(mission.items)} current")
        mode = await telemetry.flight_mode()
        if await mission_raw.is_mission_finished():
            break
        if rtl_item is not None and progress.current >= rtl_item:
            break  # the mission's own RTL item: its flying part is done
        if mode == FlightMode.RETURN_TO_LAUNCH:
            break  # the vehicle returns on its own at the mission's end (ArduPilot)
        await asyncio.sleep(POLL_S)
    say("mission finished")
    if not rtl:
        return 0
    if await telemetry.flight_mode() != FlightMode.RETURN_TO_LAUNCH:
        await action.return_to_launch()
    say("return to launch")
    deadline = time.monotonic() + rtl_wait_s
    while True:
        here = await telemetry.position()
        away = distance_m(
            here.latitude_deg, here.longitude_deg, home.latitude_deg, home.longitude_deg
        )
        if away < HOME_RADIUS_M:
            say(f"home: {away:.0f} m from it at {here.relative_altitude_m:.0f} m")
            return 0
        if time.monotonic() > deadline:
            say(f"not home after {rtl_wait_s:.0f} s ({away:.0f} m away)")
            return 1
        await asyncio.sleep(POLL_S)


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the command line and fly; the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("plan", help="a QGC .plan or QGC WPL 110 mission file")
    parser.add_argument("--connect", default=DEFAULT_CONNECT, help="MAVSDK connection URL")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="[s] wall clock")
    parser.add_argument("--no-rtl", action="store_true", help="stop when the mission ends")
    parser.add_argument(
        "--rtl-wait", type=float, default=DEFAULT_RTL_WAIT_S, help="[s] for the return home"
    )
    args = parser.parse_args(argv)
    try:
        mission = load_mission(args.plan)
        if mission.home is None:
            raise MissionFileError(args.plan, None, "the mission has no home position")
    except (MissionFileError, OSError) as error:
        print(f"fly_plan: error: {error}", file=sys.stderr)
        return 2
    return asyncio.run(fly(mission, args.connect, args.timeout, not args.no_rtl, args.rtl_wait))


if __name__ == "__main__":
    sys.exit(main())
