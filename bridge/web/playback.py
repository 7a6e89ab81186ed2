"""``sitl replay FILE.tlog --web [HOST:]PORT``: a recorded flight played in the page.

``Playback`` turns a Recording (bridge/recording/reader.py) into the page's messages:
the scene of its last mission (bridge/web/scene.py), and, at the page's rate
(bridge/web/service.py's PAGE_RATE_HZ of wall time), the frame of the recorded truth
sample at the playback's time (the sample at or before it), with the controls recorded
for that step, the mode and current item the recorded events say, and the events up
to that time in the log. Its clock is a bridge.run.pacer.Pacer at the chosen speed,
anchored anew at every play, speed change and seek. The page's commands (any page:
they change only what this playback shows): ``play``, ``pause``, ``speed`` (``speed``:
a number > 0, at most MAX_SPEED), ``seek`` (``t_s`` in [0, duration]). A seek sends
``reset`` (the page's trail and log start again), the trail up to the new time and the
events up to it. Without recorded truth (a tlog of another vehicle), the vehicle's own
telemetry is the truth (reader.telemetry_truth).
"""

import asyncio
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from bridge.recording.reader import Recording, telemetry_truth
from bridge.run.pacer import Pacer
from bridge.web import frame as web_frame
from bridge.web import scene as web_scene
from bridge.web.server import WebServer
from bridge.web.service import PAGE_RATE_HZ, event_message
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.params import params_for
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft

MAX_SPEED = 100.0  # x real time
TRAIL_SENT_MAX = 3000  # points of the trail sent after a seek (the recording thinned)
MODE_TEXT = re.compile(r"^mode (?:\S+ -> )?(\w+)")  # "mode AUTO (start)", "mode AUTO -> RTL (...)"
DEFAULT_AIRCRAFT = "c172"  # a tlog without the simulator's config
STOP_CHECK_S = 0.1  # a signal ends the playback within this [s]


class PlaybackError(ValueError):
    """A recording that cannot be played (no position at all)."""


class Playback:
    """A recording's frames at a movable clock (module docstring)."""

    def __init__(self, recording: Recording, server: WebServer, speed: float = 1.0) -> None:
        """Read what the page needs from ``recording``; ``start`` plays it on ``server``."""
        truth = recording.truth if len(recording.truth) else telemetry_truth(recording)
        if not len(truth):
            raise PlaybackError(f"{recording.path}: no truth and no GLOBAL_POSITION_INT to play")
        self.truth = truth
        self.server = server
        self.duration_s = float(truth.time_s[-1])
        mission = recording.missions[-1] if recording.missions else None
        if mission is not None:
            home = LocalFrame(**mission["home"])
            items = [MissionItem(**item) for item in mission["items"]]
        else:
            home = LocalFrame(truth.lat_deg[0], truth.lon_deg[0], truth.alt_m[0])
            items = []
        self.home = home
        wind = (0.0, 0.0, 0.0)
        heading = 0.0
        name = DEFAULT_AIRCRAFT
        if recording.config is not None:
            config = recording.world_config()
            wind = config.steady_wind.ned_mps()
            heading = config.start.euler_rad[2]
            name = config.aircraft.name
        self.wind = wind
        aircraft = load_aircraft(name)
        self.scene = web_scene.scene(
            home, heading, items, aircraft, params_for(name).loiter_radius_m, "playback"
        )
        self.north_east = np.array(
            [home.to_ne(la, lo) for la, lo in zip(truth.lat_deg, truth.lon_deg, strict=True)]
        )
        self.controls_time_s = recording.controls_time_s
        self.controls = recording.controls
        self.events = sorted(recording.events, key=lambda e: float(e.get("t_s", 0.0)))
        self.event_times = np.array([float(e.get("t_s", 0.0)) for e in self.events])
        self.modes = [
            (float(e["t_s"]), m.group(1))
            for e in self.events
            if e.get("kind") == "mode" and (m := MODE_TEXT.match(str(e.get("message"))))
        ]
        self.items_started = [
            (float(e["t_s"]), e.get("seq")) for e in self.events if e.get("kind") == "started"
        ]
        self.pacer = Pacer(speed)
        self.playing = True
        self.t_s = float(truth.time_s[0])
        self._events_sent = 0

    # --- the page's commands (the server's thread)
    def command(self, data: Mapping[str, Any]) -> str | None:
        """Carry out play, pause, speed or seek; None, or why not."""
        name = data.get("command")
        if name == "play":
            if self.t_s >= self.duration_s:
                self._seek(0.0)
            self.playing = True
            self.pacer.start(self.t_s)
        elif name == "pause":
            self.playing = False
        elif name == "speed":
            speed = data.get("speed")
            if not isinstance(speed, int | float) or not 0.0 < speed <= MAX_SPEED:
                return f"speed must be a number in (0, {MAX_SPEED:g}]"
            self.pacer = Pacer(float(speed))
            self.pacer.start(self.t_s)
        elif name == "seek":
            t = data.get("t_s")
            if not isinstance(t, int | float) or not math.isfinite(t):
                return "seek needs t_s, a number of seconds"
            self._seek(min(max(float(t), 0.0), self.duration_s))
        else:
            return f"a playback takes play, pause, speed or seek, not {name!r}"
        self._state()
        return None

    def _seek(self, t_s: float) -> None:
        self.t_s = t_s
        self.pacer.start(t_s)
        self.server.publish({"type": "reset", "t_s": t_s})
        i = self._index(t_s)
        step = max(1, (i + 1) // TRAIL_SENT_MAX)
        points = [
            (
                float(self.truth.time_s[k]),
                *map(float, self.north_east[k]),
                float(self.truth.alt_m[k] - self.home.alt_msl_m),
            )
            for k in range(0, i + 1, step)
        ]
        self.server.publish({"type": "trail", "points": points})
        self._events_sent = 0
        self._frame()

    def _state(self) -> None:
        self.server.publish(
            {
                "type": "playback",
                "playing": self.playing,
                "speed": self.pacer.speed,
                "t_s": self.t_s,
                "duration_s": self.duration_s,
            }
        )

    # --- the clock (the server's loop)
    def start(self) -> None:
        """Play from the start (the task runs in the server's loop until it closes)."""
        self.server.playback = self.command
        self.server.set_hello(playback=True, duration_s=self.duration_s, modes=[])
        self.server.publish(self.scene)
        self.server.run_soon(self._run)

    async def _run(self) -> None:
        self.pacer.start(self.t_s)
        self._state()
        period = 1.0 / PAGE_RATE_HZ
        while True:
            if self.playing:
                self.t_s = min(self.pacer.now(), self.duration_s)
                self._frame()
                if self.t_s >= self.duration_s:
                    self.playing = False
                    self._state()
            await asyncio.sleep(period)

    def _index(self, t_s: float) -> int:
        """The truth sample at or before ``t_s``."""
        return max(0, int(np.searchsorted(self.truth.time_s, t_s, side="right")) - 1)

    def frame_at(self, t_s: float) -> dict[str, Any]:
        """The page's frame of the recording at ``t_s`` [s]."""
        truth = self.truth
        i = self._index(t_s)
        frame = web_frame.kinematics(
            float(truth.time_s[i]),
            self.home,
            float(truth.lat_deg[i]),
            float(truth.lon_deg[i]),
            float(truth.alt_m[i]),
            tuple(map(float, truth.quaternion[i])),  # type: ignore[arg-type]
            tuple(map(float, truth.velocity_ned_mps[i])),  # type: ignore[arg-type]
            float(truth.true_airspeed_mps[i]),
            math.nan,  # (the calibrated airspeed is not recorded)
            self.wind,
        )
        j = int(np.searchsorted(self.controls_time_s, t_s, side="right")) - 1
        flown = Controls(*map(float, self.controls[j])) if j >= 0 else Controls()
        frame.update(web_frame.controls(flown))
        frame["mode"] = _latest(self.modes, t_s)
        frame["current"] = _latest(self.items_started, t_s)
        frame["type"] = "frame"
        return frame

    def _frame(self) -> None:
        frame = self.frame_at(self.t_s)
        self.server.publish(frame)
        upto = int(np.searchsorted(self.event_times, self.t_s, side="right"))
        for event in self.events[self._events_sent : upto]:
            self.server.publish(
                event_message(
                    float(event["t_s"]),
                    str(event.get("source", "")),
                    str(event.get("kind", "")),
                    str(event.get("message", "")),
                )
            )
        self._events_sent = max(self._events_sent, upto)


def _latest(timeline: list[tuple[float, Any]], t_s: float) -> Any:
    """The value of the last (time, value) at or before ``t_s`` (None: none yet)."""
    value = None
    for time_s, v in timeline:
        if time_s > t_s:
            break
        value = v
    return value


def serve_playback(recording: Recording, host: str, port: int, speed: float) -> int:
    """Serve ``recording`` in the page on ``host:port`` until Ctrl-C / SIGTERM; exit status 0."""
    import threading

    from bridge.run.stop import StopFlag, stop_on_signals
    from bridge.web.service import hello

    if not (math.isfinite(speed) and 0.0 < speed <= MAX_SPEED):
        raise ValueError(f"--speed with --web must be a number in (0, {MAX_SPEED:g}], got {speed}")
    stop = StopFlag()
    server = WebServer(host, port, hello=hello(modes=(), playback=True))
    playback = Playback(recording, server, speed)
    server.start()
    try:
        playback.start()
        print(f"sitl: web page at {server.url} (playback of {recording.path})", flush=True)
        with stop_on_signals(stop):
            wake = threading.Event()
            while not stop:
                wake.wait(STOP_CHECK_S)
    finally:
        server.close()
    print(f"sitl: playback stopped ({stop.name})", flush=True)
    return 0
