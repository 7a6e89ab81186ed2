"""A MAVSDK (pip ``mavsdk`` 4.x, ``mavsdk.asyncio``) client flying a mission, as a script.

    python tests/support/clients/mavsdk_mission.py --port P --waypoints '[[lat, lon, alt], ...]'
        [--takeoff '[lat, lon, alt]'] [--param NAME --param-value V --param-bad V]
        [--timeout S] [--mission-timeout S] [--connect-timeout S]

Listens on udpin 127.0.0.1:P (the vehicle sends to it, as to 14540), then, each step
under a wall-clock timeout: connect to the first autopilot; wait for its health
(global position, home, armable), a position and a home; upload the mission (alt
above home [m]; with ``--takeoff`` a take-off item first, MAVSDK's vehicle action
TAKEOFF) and download it back; arm; start it; follow its progress until MAVSDK says
it is finished; hold (the vehicle switches to RTL by itself at the end of a
mission, as ArduPlane does); return to launch and wait until the vehicle is on its
way home (flight mode RETURN_TO_LAUNCH and ``RTL_CLOSER_M`` nearer home than at the
command); read the parameter NAME, set it to V, read it back, and try the
out-of-range value (expected refused).

Every step prints one line ``STEP {json}`` (``name``, wall ``t`` [s] since the
start, and what it saw); the last line is ``DONE {json}`` with the summary, or
``FAILED {json}`` with the step and the error (exit status 1). MAVSDK's own
warnings and errors are printed as ``MAVSDK <level> <text>`` lines.
"""

import argparse
import asyncio
import json
import math
import sys
import time
from collections.abc import AsyncIterator, Awaitable
from typing import Any, TypeVar

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, System
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.logging import LogLevel, log_subscribe
from mavsdk.plugins.telemetry import FlightMode

EARTH_RADIUS_M = 6371000.0  # mean radius, for flat-earth distances between nearby points
RTL_CLOSER_M = 300.0  # on the way home: this much nearer than at the RTL command [m]
T = TypeVar("T")
START = time.monotonic()


def emit(kind: str, **data: Any) -> None:
    """One ``KIND {json}`` line on stdout, with the wall time since the start."""
    data["t"] = round(time.monotonic() - START, 3)
    print(kind, json.dumps(data, default=str), flush=True)


def on_log(level: LogLevel, message: str, file: str | None, line: int) -> bool:
    """MAVSDK's log: warnings and errors as lines, the rest dropped."""
    if level >= LogLevel.WARN:
        print(f"MAVSDK {level.name} {message}", flush=True)
    return True


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Flat-earth distance [m] between two nearby points [deg]."""
    north = math.radians(lat2 - lat1) * EARTH_RADIUS_M
    east = math.radians(lon2 - lon1) * EARTH_RADIUS_M * math.cos(math.radians(lat1))
    return math.hypot(north, east)


async def first(stream: AsyncIterator[T], condition: Any = lambda _: True) -> T:
    """The first item of ``stream`` meeting ``condition``."""
    async for item in stream:
        if condition(item):
            return item
    raise RuntimeError("the stream ended")


class Steps:
    """Runs named steps under timeouts and reports them."""

    def __init__(self, timeout_s: float) -> None:
        """Each step gets at most ``timeout_s`` of wall time unless told otherwise."""
        self.timeout_s = timeout_s
        self.current = "start"

    async def run(self, name: str, work: Awaitable[T], timeout_s: float | None = None) -> T:
        """Await ``work`` as step ``name`` (asyncio.TimeoutError after the timeout)."""
        self.current = name
        return await asyncio.wait_for(work, timeout_s or self.timeout_s)


async def fly(args: argparse.Namespace, steps: Steps) -> dict[str, Any]:
    """The client's whole session (module docstring); the summary."""
    waypoints = json.loads(args.waypoints)
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{args.port}")
        system: System | None = await steps.run(
            "connect", mavsdk.first_autopilot(timeout_s=-1.0), args.connect_timeout
        )
        if system is None:
            raise RuntimeError("no autopilot appeared")
        emit(
            "STEP",
            name="connect",
            system_id=await system.get_system_id(),
            autopilot=(await system.autopilot_type()).name,
            vehicle=(await system.vehicle_type()).name,
        )
        telemetry = TelemetryAsync(system)
        action = ActionAsync(system)
        mission = MissionAsync(system)
        param = ParamAsync(system)

        # as MAVSDK's examples do: wait for the vehicle to say it has a position, a
        # home and passes its pre-arm checks (SYS_STATUS health, HOME_POSITION)
        health = await steps.run(
            "health",
            first(
                telemetry.subscribe_health(),
                lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
            ),
        )
        emit(
            "STEP",
            name="health",
            global_position_ok=health.is_global_position_ok,
            home_position_ok=health.is_home_position_ok,
            armable=health.is_armable,
        )
        position = await steps.run("position", first(telemetry.subscribe_position()))
        in_air = await steps.run("position", first(telemetry.subscribe_in_air()))
        mode = await steps.run("position", first(telemetry.subscribe_flight_mode()))
        emit(
            "STEP",
            name="position",
            lat=position.latitude_deg,
            lon=position.longitude_deg,
            rel_alt=position.relative_altitude_m,
            in_air=in_air,
            flight_mode=mode.name,
        )
        home = await steps.run("home", first(telemetry.subscribe_home()))
        emit(
            "STEP",
            name="home",
            lat=home.latitude_deg,
            lon=home.longitude_deg,
            alt=home.absolute_altitude_m,
        )

        items = [
            MissionItem(
                latitude_deg=lat,
                longitude_deg=lon,
                relative_altitude_m=alt,
                speed_m_s=math.nan,
                is_fly_through=True,
                acceptance_radius_m=math.nan,
            )
            for lat, lon, alt in waypoints
        ]
        if args.takeoff is not None:  # a runway start: a take-off item first
            lat, lon, alt = json.loads(args.takeoff)
            items.insert(
                0,
                MissionItem(
                    latitude_deg=lat,
                    longitude_deg=lon,
                    relative_altitude_m=alt,
                    speed_m_s=math.nan,
                    is_fly_through=True,
                    acceptance_radius_m=math.nan,
                    vehicle_action=MissionItem.VehicleAction.TAKEOFF,
                ),
            )
        await steps.run("upload", mission.set_return_to_launch_after_mission(False))
        await steps.run("upload", mission.upload_mission(MissionPlan(items)))
        emit("STEP", name="upload", items=len(items))
        plan = await steps.run("download", mission.download_mission())
        emit(
            "STEP",
            name="download",
            items=[
                [i.latitude_deg, i.longitude_deg, i.relative_altitude_m] for i in plan.mission_items
            ],
        )

        before = await steps.run("arm", first(telemetry.subscribe_armed()))
        await steps.run("arm", action.arm())
        armed = await steps.run("arm", first(telemetry.subscribe_armed(), bool))
        emit("STEP", name="arm", armed_before=before, armed=armed)

        await steps.run("start", mission.start_mission())
        mode = await steps.run(
            "start", first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION)
        )
        emit("STEP", name="start", flight_mode=mode.name)

        progress_seen: list[list[int]] = []

        async def follow() -> None:
            async for progress in mission.subscribe_mission_progress():
                pair = [progress.current, progress.total]
                if not progress_seen or progress_seen[-1] != pair:
                    progress_seen.append(pair)
                    emit("STEP", name="progress", current=pair[0], total=pair[1])
                at_end = progress.total > 0 and progress.current >= progress.total
                if at_end and await mission.is_mission_finished():
                    return

        await steps.run("progress", follow(), args.mission_timeout)
        finished = await mission.is_mission_finished()
        in_air = await steps.run("finished", first(telemetry.subscribe_in_air()))
        emit("STEP", name="finished", finished=finished, progress=progress_seen, in_air=in_air)

        # The vehicle goes to RTL itself at the end (ArduPlane does): hold first, so
        # the RTL below is a change MAVSDK commands and sees.
        await steps.run("hold", action.hold())
        mode = await steps.run(
            "hold", first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD)
        )
        emit("STEP", name="hold", flight_mode=mode.name)

        here = await first(telemetry.subscribe_position())
        start_distance = distance_m(
            here.latitude_deg, here.longitude_deg, home.latitude_deg, home.longitude_deg
        )
        await steps.run("rtl", action.return_to_launch())
        mode = await steps.run(
            "rtl",
            first(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH),
        )

        def closer(p: Any) -> bool:
            d = distance_m(p.latitude_deg, p.longitude_deg, home.latitude_deg, home.longitude_deg)
            return d < start_distance - RTL_CLOSER_M

        near = await steps.run("rtl", first(telemetry.subscribe_position(), closer))
        emit(
            "STEP",
            name="rtl",
            flight_mode=mode.name,
            from_home_m=round(start_distance, 1),
            now_from_home_m=round(
                distance_m(
                    near.latitude_deg, near.longitude_deg, home.latitude_deg, home.longitude_deg
                ),
                1,
            ),
        )

        before = await steps.run("param", param.get_param_float(args.param))
        await steps.run("param", param.set_param_float(args.param, args.param_value))
        after = await steps.run("param", param.get_param_float(args.param))
        refused = None
        if args.param_bad is not None:
            try:
                await steps.run("param", param.set_param_float(args.param, args.param_bad))
                refused = False
            except TimeoutError:
                raise
            except Exception as error:  # MAVSDK's ParamError: the vehicle said no
                refused = f"{type(error).__name__}: {error}"
        kept = await steps.run("param", param.get_param_float(args.param))
        emit("STEP", name="param", before=before, after=after, refused=refused, kept=kept)
        return {
            "connect_to_done_s": round(time.monotonic() - START, 3),
            "progress": progress_seen,
            "param": [before, after, kept],
        }


def main() -> int:
    """Parse the arguments, fly, report; 0 on success."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--waypoints", required=True, help="JSON [[lat, lon, alt_rel_m], ...]")
    parser.add_argument(
        "--takeoff", help="JSON [lat, lon, alt_rel_m]: a take-off item first (runway start)"
    )
    parser.add_argument("--param", default="WP_LOITER_RAD")
    parser.add_argument("--param-value", type=float, default=350.0)
    parser.add_argument("--param-bad", type=float, default=None)
    parser.add_argument("--timeout", type=float, default=20.0, help="per step [s wall]")
    parser.add_argument("--mission-timeout", type=float, default=60.0, help="[s wall]")
    parser.add_argument(
        "--connect-timeout", type=float, default=60.0, help="until the vehicle appears [s wall]"
    )
    args = parser.parse_args()
    log_subscribe(on_log)
    steps = Steps(args.timeout)
    try:
        summary = asyncio.run(fly(args, steps))
    except BaseException as error:
        emit("FAILED", step=steps.current, error=f"{type(error).__name__}: {error}")
        return 1
    emit("DONE", **summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
