"""bridge.web.server, service and playback: a real server on an ephemeral loopback port.

An aiohttp client connects as a page would: the greeting (hello, scene, trail, events),
the frames, read-only refusals, commands reaching a real FlightLoop, the Origin rule,
the bounded queue of a slow page, and a playback's commands on a recorded flight.
"""

import asyncio
import json
import time

import aiohttp
import pytest
from recorded_flight import fly_recorded

from bridge.recording.reader import load_recording
from bridge.run.builtin import BuiltinRequest, MissionPlan, build_loop
from bridge.web import server as web_server
from bridge.web.playback import Playback
from bridge.web.server import WebServer, _Client
from bridge.web.service import WebService, hello
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft

pytestmark = pytest.mark.process  # (sockets with a peer: the page's)

HOME = LocalFrame(35.1452, -106.7953, 1779.0)
TIMEOUT_S = 10.0


def flight_loop():
    plan = MissionPlan((MissionItem.waypoint(*HOME.to_geodetic(2000.0, 0.0), 300.0),), HOME)
    loop, _ = build_loop(BuiltinRequest(aircraft=load_aircraft("c172"), mission=plan))
    return loop


async def session(url: str, *, origin: str | None = None, send=(), until=lambda m: False):
    """Connect as a page, send ``send``, collect messages until ``until(message)``."""
    headers = {"Origin": origin} if origin else {}
    seen = []
    async with (
        aiohttp.ClientSession() as client,
        client.ws_connect(url + "ws", headers=headers) as ws,
    ):
        for command in send:
            await ws.send_str(json.dumps(command))
        async with asyncio.timeout(TIMEOUT_S):
            async for message in ws:
                seen.append(json.loads(message.data))
                if until(seen[-1]):
                    break
    return seen


def talk(url: str, **kwargs):
    return asyncio.run(session(url, **kwargs))


@pytest.fixture
def served():
    servers = []

    def serve(**kwargs) -> WebServer:
        server = WebServer("127.0.0.1", 0, hello=hello(), **kwargs).start()
        servers.append(server)
        return server

    yield serve
    for server in servers:
        server.close()


def test_a_page_is_greeted_with_the_scene_trail_and_events_then_gets_frames(served):
    server = served()
    loop = flight_loop()
    service = WebService(server, loop, loop.world.config.aircraft)
    service.after_step(loop)  # due at once: the first frame
    seen = talk(server.url, until=lambda m: m["type"] == "trail")
    kinds = [m["type"] for m in seen]
    assert kinds[:3] == ["hello", "scene", "trail"]
    assert seen[0]["controls"] is False and "RTL" in seen[0]["modes"]
    assert "gps-loss" in seen[0]["faults"]
    assert len(seen[1]["items"]) == 1 and seen[2]["points"][0][0] == loop.time_s
    for _ in range(5):
        loop.step_update()
    service.feed.ticker.next_s = 0.0  # (due now)
    late = []

    async def page():
        async with (
            aiohttp.ClientSession() as client,
            client.ws_connect(server.url + "ws") as ws,
        ):
            async with asyncio.timeout(TIMEOUT_S):
                async for message in ws:
                    late.append(json.loads(message.data))
                    if late[-1]["type"] == "trail":
                        service.after_step(loop)  # a frame while the page watches
                    if late[-1]["type"] == "frame":
                        return

    asyncio.run(page())
    frame = late[-1]
    assert frame["t_s"] == loop.time_s and frame["mode"] == "AUTO"


def test_a_read_only_page_is_refused_commands(served):
    server = served()
    seen = talk(server.url, send=[{"command": "mode", "mode": "RTL"}],
                until=lambda m: m["type"] == "ack")  # fmt: skip
    assert seen[-1]["ok"] is False and "read-only" in seen[-1]["error"]
    assert not server.has_commands


def test_with_controls_a_command_reaches_the_vehicle_at_its_next_look(served):
    server = served(controls=True)
    loop = flight_loop()
    while not loop.active:  # (the autopilot flies once its estimator has settled)
        assert loop.step_update()
    service = WebService(server, loop, loop.world.config.aircraft)
    talk(server.url, send=[{"command": "mode", "mode": "LOITER"}, {"command": "fail",
         "fault": "no-such-fault"}], until=lambda m: m["type"] == "trail")  # fmt: skip
    deadline = time.monotonic() + TIMEOUT_S  # (the server reads them in its own thread)
    while len(server._commands) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    service.feed.ticker.next_s = 0.0  # (due now)
    service.after_step(loop)  # applies them, answers them
    loop.step_update()
    assert loop.autopilot.mode is Mode.LOITER
    assert not server.has_commands
    assert any(e.kind == "mode" and "web page" in e.message for e in loop.autopilot.events)


def test_a_page_of_another_origin_may_not_command(served):
    server = served(controls=True)
    seen = talk(server.url, origin="http://evil.example", send=[{"command": "rtl"}],
                until=lambda m: m["type"] == "ack")  # fmt: skip
    assert seen[0]["controls"] is False
    assert seen[-1]["ok"] is False and not server.has_commands


def test_a_slow_page_loses_the_oldest_frames_not_memory():
    client = _Client.__new__(_Client)
    client.queue = __import__("collections").deque()
    client.wake = asyncio.Event()
    dropped = sum(client.put(str(k)) for k in range(web_server.CLIENT_QUEUE + 10))
    assert dropped == 10 and len(client.queue) == web_server.CLIENT_QUEUE
    assert client.queue[0] == "10"


def test_without_built_assets_the_page_says_how_to_build_them(served, tmp_path):
    server = served(static_dir=tmp_path)

    async def get():
        async with aiohttp.ClientSession() as client, client.get(server.url) as response:
            return response.status, await response.text()

    status, text = asyncio.run(get())
    assert status == 503 and "npm run build" in text


def test_a_port_in_use_is_an_oserror(served):
    server = served()
    with pytest.raises(OSError):
        WebServer("127.0.0.1", server.port).start()


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("playback") / "flight.tlog"
    fly_recorded(path, 12.0)
    return load_recording(path)


def test_a_playback_frame_is_the_recorded_sample(recording, served):
    playback = Playback(recording, served())
    truth = recording.truth
    frame = playback.frame_at(5.01)  # between samples: the one before
    assert frame["t_s"] == pytest.approx(5.0)
    i = list(truth.time_s).index(frame["t_s"])
    assert frame["lat_deg"] == truth.lat_deg[i] and frame["alt_msl_m"] == truth.alt_m[i]
    assert playback.scene["items"][0]["command"] == "NAV_WAYPOINT"
    assert playback.duration_s == pytest.approx(12.0)


def test_a_playback_refuses_bad_commands_and_seeks_within_the_recording(recording, served):
    playback = Playback(recording, served())
    assert "speed" in playback.command({"command": "speed", "speed": 0})
    assert "speed" in playback.command({"command": "speed", "speed": "fast"})
    assert "t_s" in playback.command({"command": "seek", "t_s": float("nan")})
    assert "play, pause" in playback.command({"command": "mode", "mode": "RTL"})
    assert playback.command({"command": "pause"}) is None and not playback.playing
    assert playback.command({"command": "seek", "t_s": 1e9}) is None
    assert playback.t_s == playback.duration_s
    assert playback.command({"command": "play"}) is None and playback.t_s == 0.0  # again
    assert playback.command({"command": "speed", "speed": 8}) is None
    assert playback.pacer.speed == 8.0
