"""``sitl fly --autopilot ardupilot``: the world flown by ArduPilot over its JSON SITL link.

ArduPilot drives the clock (docs/PROTOCOL.md section 6): every servo packet with a
new frame_count is one physics step of ours (SITL_DT_S, 4 ms) holding the controls
its pulses give (the profile's ``[servos]`` map), answered with the state after
the step; ArduPilot blocks until that answer, so the lockstep needs no timeout of
ours. A frame_count seen again (ArduPilot re-sends when an answer was lost) is
answered with the last reply, without a step; one that went down, or a new
autopilot taking over from a silent one (bridge.ardupilot.link), means ArduPilot
restarted: the vehicle is reset to its start. A frame_count that jumps is counted
(``missed``) and stepped once.

One physics step per frame, whatever ArduPilot's frame_rate says: ArduPilot times
its sensors by our ``timestamp`` and adapts its frame time to it (SIM_JSON.cpp
recv_fdm: adjust_frame_time(1 / deltat)), so its 50 Hz loop sees 250 Hz of IMU
samples, the rate PX4 gets from us too.

Pacing: ``speed`` times real time, or none (``math.inf``, the default here:
ArduPilot paces itself with its ``--speedup``). The run ends at ``duration_s`` of
simulated time, at a crash, or at SIGINT / SIGTERM (bridge.run.stop); however it
ends the socket is closed, the recording flushed and closed and the stats printed.
Exit status 0, 1 crash, 130 a second Ctrl-C.
"""

import argparse
import math
import sys
from dataclasses import dataclass
from typing import IO, TYPE_CHECKING

from bridge.ardupilot.codec import Origin, encode_reply
from bridge.ardupilot.link import BASE_PORT, INSTANCE_PORT_STEP, TAKEOVER_S, ArduPilotLink
from bridge.ardupilot.parm import params_file, read_parm
from bridge.px4.run import (
    EXIT_DEPARTED,
    STOP_CHECK_S,
    LinkRequest,
    build_world,
    link_request_fields,
    report_end,
    speed_factor,
)
from bridge.run.hooks import RunHooks
from bridge.run.pacer import Pacer
from bridge.run.stop import EXIT_INTERRUPTED, StopFlag, stop_on_signals
from sitl.model.state import Controls
from sitl.profile.servos import ServoMixer
from sitl.sim.simulation import CrashError, NonFiniteStateError
from sitl.sim.world import World

if TYPE_CHECKING:
    from bridge.recording.recorder import TlogRecorder
    from bridge.run.views import RunViews

# a pulse outside this range [us] is no servo's: the packet's controls are refused
PWM_VALID_MAX_US = 3000
# the loiter circle the page draws [m] when the profile's parameter file sets none:
# ArduPlane's WP_LOITER_RAD default (ArduPlane/Parameters.cpp)
ARDUPLANE_LOITER_RADIUS_M = 60.0


@dataclass(frozen=True)
class ArduPilotRequest(LinkRequest):
    """Everything ``sitl fly --autopilot ardupilot`` needs, validated."""

    port: int = BASE_PORT
    speed: float = math.inf  # ArduPilot paces itself (--speedup)
    takeover_s: float = TAKEOVER_S  # a silent autopilot is gone after this [s]

    def world(self) -> tuple[World, Controls]:
        """The world at home (bridge.px4.run.build_world: the one start of both links)."""
        return build_world(self)

    def origin(self) -> Origin:
        """ArduPilot's origin: the home (``-O lat,lon,alt,yaw`` must say the same)."""
        return Origin(self.lat_deg, self.lon_deg, self.field_elevation_m)

    def home_argument(self) -> str:
        """ArduPilot's ``-O`` (``--home``) value for this home: lat,lon,alt,yaw."""
        return f"{self.lat_deg!r},{self.lon_deg!r},{self.field_elevation_m!r},{self.heading_deg!r}"


def _say(out: IO[str], text: str) -> None:
    print(text, file=out, flush=True)


def fly(
    request: ArduPilotRequest,
    out: IO[str] | None = None,
    stop: StopFlag | None = None,
    hooks: "RunHooks | None" = None,
) -> int:
    """Serve ArduPilot (module docstring); the exit status.

    SIGINT and SIGTERM stop it from the start to the printed stats (bridge.run.stop).
    ``hooks`` (the launcher's): told when the socket is bound (ArduPilot is
    started then) and after each step (and may end the run).
    """
    out = out or sys.stdout
    stop = stop if stop is not None else StopFlag()
    try:
        with stop_on_signals(stop):
            return _serve(request, out, stop, hooks)
    except KeyboardInterrupt:
        _say(sys.stderr, "sitl: interrupted again: stopped at once")
        return EXIT_INTERRUPTED


def _serve(request: ArduPilotRequest, out: IO[str], stop: StopFlag, hooks: RunHooks | None) -> int:
    world, controls = request.world()
    link = ArduPilotLink(request.host, request.port, request.takeover_s)
    _say(out, f"sitl: waiting for ArduPilot's servo packets on UDP {link.host}:{link.port}")
    from bridge.recording.recorder import open_link_recording

    try:
        recorder = open_link_recording(
            request.record, world.config, "ardupilot", lambda line: _say(out, line)
        )
    except ValueError:
        link.close()
        raise
    views = None
    try:
        views = _views(request, out)
        if hooks is not None:
            hooks.bound(link)
        return _loop(request, world, link, controls, out, recorder, stop, hooks, views)
    finally:
        link.close()
        if views is not None:
            views.close()
        if recorder is not None:
            recorder.close()
        _say(out, f"sitl: stats {link.stats.line()}")


def _views(request: ArduPilotRequest, out: IO[str]) -> "RunViews | None":
    """The page and FlightGear output the arguments ask for (bridge.run.views)."""
    from bridge.run.views import views_of

    return views_of(
        request,
        loiter_radius_m=_loiter_radius_m(request.aircraft.name),
        source="ardupilot",
        say=lambda line: _say(out, line),
    )


def _loiter_radius_m(profile: str) -> float:
    """WP_LOITER_RAD [m] of the profile's parameter file (the JSON link carries none)."""
    try:
        values = read_parm(params_file(profile))
    except ValueError:
        return ARDUPLANE_LOITER_RADIUS_M
    return abs(values.get("WP_LOITER_RAD", ARDUPLANE_LOITER_RADIUS_M))


def _loop(
    request: ArduPilotRequest,
    world: World,
    link: ArduPilotLink,
    controls: Controls,
    out: IO[str],
    recorder: "TlogRecorder | None",
    stop: StopFlag,
    hooks: RunHooks | None = None,
    views: "RunViews | None" = None,
) -> int:
    """Answer servo packets until the end (module docstring); the exit status."""
    if recorder is not None:
        controls = controls.float32()
    mixer = ServoMixer(request.aircraft.servos)
    needed = mixer.needed
    origin = request.origin()
    stats = link.stats
    simulation = world.simulation
    dt_s = world.config.simulation.dt_s
    end_s = math.inf if request.duration_s is None else request.duration_s - 0.5 * dt_s
    pacer = Pacer(request.speed)
    paced = pacer.paced
    last_count = -1
    reply = b""
    steps = 0
    try:
        while simulation.time_s < end_s and stop.signal is None:
            got = link.receive(STOP_CHECK_S)
            if got is None:
                if hooks is not None and not hooks.idle():
                    break
                continue
            packet, new = got
            count = packet.frame_count
            if count == last_count and not new:
                stats.repeated += 1
                link.reply(reply)
                continue
            if (new and last_count >= 0) or count < last_count:
                stats.restarts += 1
                _say(out, f"sitl: ArduPilot restarted (frame {last_count} -> {count}): reset")
                world, controls = request.world()
                simulation = world.simulation
                if recorder is not None:
                    controls = controls.float32()
            elif last_count >= 0 and count > last_count + 1:
                stats.missed += count - last_count - 1
            if steps == 0 or count < last_count or new:
                pacer.start(simulation.time_s)
            last_count = count
            pwm = packet.pwm_us
            if len(pwm) >= needed and max(pwm) <= PWM_VALID_MAX_US:
                controls = mixer(pwm)
                if recorder is not None:
                    controls = controls.float32()
            else:
                stats.rejected_pwm += 1
                if stats.rejected_pwm == 1:
                    _say(out, f"sitl: frame {count}: pulses out of range; previous controls held")
            world.step(controls)
            steps += 1
            if recorder is not None:
                recorder.record_world(world, controls)
            if paced:
                pacer.wait(simulation.time_s)
            reply = encode_reply(simulation.truth(), origin)
            link.reply(reply)
            if views is not None:
                # the JSON link carries no mode or arming: the page shows the autopilot
                views.after_step(world, controls, {"mode": "ArduPilot", "armed": None})
            if hooks is not None and not hooks.after_step(world):
                break
    except (CrashError, NonFiniteStateError) as error:
        _say(out, f"sitl: error: {error}")
        report_end(world, controls, steps, out)
        return EXIT_DEPARTED
    if stop:
        _say(out, f"sitl: {stop.name} at t = {world.time_s:.3f} s; run ended")
    elif simulation.time_s >= end_s:
        _say(out, f"sitl: duration reached at t = {world.time_s:.3f} s")
    report_end(world, controls, steps, out)
    return 0


def request_from_args(args: argparse.Namespace) -> ArduPilotRequest:
    """The request of parsed ``sitl fly --autopilot ardupilot`` arguments (ValueError: bad one)."""
    return ArduPilotRequest(
        **link_request_fields(args),
        port=args.port if args.port is not None else BASE_PORT + INSTANCE_PORT_STEP * args.instance,
        speed=speed_factor(args.speed or "max"),
    )


def fly_from_args(args: argparse.Namespace) -> int:
    """Run ``sitl fly --autopilot ardupilot`` from parsed arguments."""
    return fly(request_from_args(args))
