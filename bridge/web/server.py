"""The web server of ``--web``: aiohttp in its own thread, fed by the simulator through a slot.

The simulator's loop is synchronous and never waits on a browser (as MQTT's link,
bridge/mqtt/link.py). ``publish(message)`` JSON-encodes one message on the
simulator's thread and hands it to the server's asyncio loop
(``call_soon_threadsafe``): microseconds, at the page's rate (bridge.run.pacer.WallTicker,
10-30 Hz of wall time whatever the simulation speed). The server thread serves:

- ``/``: the page (``bridge/web/static``, built from ``web/`` by ``npm run build``;
  setup.py builds it at install); a 503 naming the fix when it was not built;
- ``/ws``: a WebSocket per page. On connect a ``hello`` (whether the page may send
  controls, whether this is a playback, the modes and fault kinds), the scene (and
  a playback's state), the trail so far and the recent events; then every message
  as published. Each page has a bounded queue (``CLIENT_QUEUE``): a page that does not
  keep up loses the oldest frames, never the simulator's time.

Messages from a page are JSON commands (bridge/mqtt/commands.py's grammar: mode, rtl,
fail, wind; a playback's play, pause, speed, seek): with controls off each is answered
``{"type": "ack", "ok": false, "error": "read-only ..."}``; else it waits in
``commands()`` for the simulator's next look (or goes to the playback's handler).
A WebSocket whose Origin is not the page's own host is refused commands (another site
open in the same browser must not fly the vehicle). ``close()`` stops the server and
joins the thread.
"""

import asyncio
import contextlib
import json
import logging
import sys
import threading
from collections import deque
from collections.abc import Callable, Coroutine, Mapping
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from bridge.mqtt.telemetry import encode

LOG = logging.getLogger("bridge.web")
STATIC_DIR = Path(__file__).resolve().parent / "static"
NOT_BUILT = (
    "sitl --web: the page's assets are not built ({where} has no index.html): "
    "run `npm ci && npm run build` in web/ (pip install -e . does it)"
)
# Bounds: queued messages per page (~3 s at 20 Hz), trail points kept (5 min at 20 Hz),
# events kept for a page that connects later, commands waiting for the simulator.
CLIENT_QUEUE = 64
TRAIL_POINTS = 6000
EVENTS_KEPT = 200
COMMAND_QUEUE = 100
MAX_COMMAND_BYTES = 4096  # a command is a few dozen bytes (bridge.mqtt.commands)
# The kinds whose last message a page that connects later is sent at once.
STICKY = ("scene", "playback")
START_TIMEOUT_S = 10.0
CLOSE_TIMEOUT_S = 5.0

PlaybackHandler = Callable[[Mapping[str, Any]], str | None]


class WebServer:
    """The page and its WebSocket on ``host:port`` (module docstring)."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        controls: bool = False,
        hello: Mapping[str, Any] | None = None,
        static_dir: Path = STATIC_DIR,
    ) -> None:
        """Set up (``start`` serves); ``hello`` adds keys to the hello message."""
        self.host, self.port = host, port
        self.controls = controls
        self.static_dir = static_dir
        self._hello = {"type": "hello", "controls": controls, **(hello or {})}
        self._sticky: dict[str, str] = {}  # the last message of each STICKY kind
        self._trail: deque[tuple[float, float, float, float]] = deque(maxlen=TRAIL_POINTS)
        self._events: deque[str] = deque(maxlen=EVENTS_KEPT)
        self._clients: set[_Client] = set()
        self._commands: deque[dict[str, Any]] = deque(maxlen=COMMAND_QUEUE)
        self._lock = threading.Lock()
        self.playback: PlaybackHandler | None = None  # a replay's play/pause/speed/seek
        self._tasks: set[asyncio.Future[None]] = set()
        self.loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._main, name="sitl-web", daemon=True)
        self.sent = 0  # messages handed to pages
        self.dropped = 0  # messages a slow page did not take

    # --- the simulator's side
    def start(self) -> "WebServer":
        """Serve from the server thread; OSError (a port in use) raised here."""
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise OSError(f"web server on {self.host}:{self.port} did not start")
        if self._error is not None:
            raise self._error
        return self

    def set_hello(self, **keys: Any) -> None:
        """Add ``keys`` to the hello of the pages that connect from now on."""
        self._hello.update(keys)

    @property
    def url(self) -> str:
        """The page's address (the port bound, also for port 0)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    @property
    def has_commands(self) -> bool:
        """A command waits for the simulator."""
        return bool(self._commands)

    def commands(self) -> list[dict[str, Any]]:
        """The commands received since the last call (JSON objects), oldest first."""
        with self._lock:
            out = list(self._commands)
            self._commands.clear()
        return out

    def publish(self, message: Mapping[str, Any]) -> None:
        """Send a message (``type``: scene, frame, event, ack, ...) to every page; never blocks."""
        text = encode(message)
        kind = message.get("type")
        point = None
        if kind == "frame":
            point = (message["t_s"], message["north_m"], message["east_m"], message["alt_m"])
        if self.loop is not None:
            with contextlib.suppress(RuntimeError):  # (the loop closed: the run is ending)
                self.loop.call_soon_threadsafe(self._deliver, str(kind), text, point)

    def run_soon(self, task: Callable[[], Coroutine[Any, Any, None]]) -> None:
        """Run ``task()`` in the server's loop (a playback's clock); cancelled at close."""
        if self.loop is not None:
            self.loop.call_soon_threadsafe(self._start_task, task)

    def _start_task(self, task: Callable[[], Coroutine[Any, Any, None]]) -> None:
        future = asyncio.ensure_future(task())
        self._tasks.add(future)
        future.add_done_callback(_log_failure)

    def close(self) -> None:
        """Stop serving and join the thread (bounded)."""
        loop = self.loop
        if loop is not None and self._thread.is_alive():
            with contextlib.suppress(RuntimeError):
                asyncio.run_coroutine_threadsafe(self._stop(), loop).result(CLOSE_TIMEOUT_S)
            self._thread.join(CLOSE_TIMEOUT_S)

    # --- the server thread
    def _main(self) -> None:
        loop = asyncio.new_event_loop()
        try:
            loop.run_until_complete(self._serve())
        except BaseException as error:  # the bind failed: told to start()
            self._error = error
            loop.close()
            self._ready.set()
            return
        self.loop = loop
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            loop.run_until_complete(loop.shutdown_asyncgens())
            loop.close()

    async def _serve(self) -> None:
        app = web.Application()
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/", self._index)
        if (self.static_dir / "assets").is_dir():
            app.router.add_static("/assets", self.static_dir / "assets")
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        await site.start()
        self._runner = runner
        server = site._server
        if server is not None and server.sockets:  # type: ignore[attr-defined]
            self.port = server.sockets[0].getsockname()[1]  # type: ignore[attr-defined]

    async def _stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        for client in list(self._clients):
            await client.ws.close()
        if self._runner is not None:
            await self._runner.cleanup()
        asyncio.get_running_loop().call_soon(asyncio.get_running_loop().stop)

    def _deliver(self, kind: str, text: str, point: tuple[float, ...] | None) -> None:
        if kind in STICKY:
            self._sticky[kind] = text
        elif kind == "event":
            self._events.append(text)
        elif kind == "reset":  # a playback's seek: the trail starts again
            self._trail.clear()
        if point is not None:
            self._trail.append(point)  # type: ignore[arg-type]
        for client in self._clients:
            self.dropped += client.put(text)
            self.sent += 1

    async def _index(self, request: web.Request) -> web.StreamResponse:
        index = self.static_dir / "index.html"
        if not index.is_file():
            return web.Response(status=503, text=NOT_BUILT.format(where=self.static_dir))
        return web.FileResponse(index, headers={"Cache-Control": "no-store"})

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        # compress=False: aiohttp would deflate every frame for a browser that offers
        # permessage-deflate (all do), in this process, for a few hundred bytes on loopback
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=MAX_COMMAND_BYTES, compress=False)
        await ws.prepare(request)
        may_command = self.controls and _same_origin(request)
        client = _Client(ws)
        greeting = [encode({**self._hello, "controls": may_command})]  # (unbounded: once)
        greeting.extend(self._sticky.values())
        greeting.append(encode({"type": "trail", "points": list(self._trail)}))
        client.queue.extend([*greeting, *self._events])
        client.wake.set()
        self._clients.add(client)
        sender = asyncio.create_task(client.send_all())
        try:
            async for message in ws:
                if message.type == WSMsgType.TEXT:
                    self._command(client, message.data, may_command)
        finally:
            self._clients.discard(client)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await sender
        return ws

    def _command(self, client: "_Client", text: str, may_command: bool) -> None:
        """One command from a page: to the playback, the simulator, or refused."""
        try:
            data = json.loads(text)
            if not isinstance(data, dict) or not isinstance(data.get("command"), str):
                raise ValueError("expected a JSON object with a command")
        except ValueError as error:
            client.put(encode({"type": "ack", "ok": False, "error": str(error)}))
            return
        if self.playback is not None:
            refused = self.playback(data)
            answer = {"type": "ack", "ok": refused is None, "command": data["command"]}
            client.put(encode({**answer, "error": refused}))
            return
        if not may_command:
            client.put(
                encode(
                    {
                        "type": "ack",
                        "ok": False,
                        "command": data["command"],
                        "error": "read-only: start with --web-controls to command from the page",
                    }
                )
            )
            return
        with self._lock:
            self._commands.append(data)


def _log_failure(future: "asyncio.Future[None]") -> None:
    """Say why a server task ended, unless it was cancelled (the server closing)."""
    if not future.cancelled() and future.exception() is not None:
        LOG.error("web: task failed: %r", future.exception())
        print(f"sitl: web: error: {future.exception()!r}", file=sys.stderr, flush=True)


def _same_origin(request: web.Request) -> bool:
    """The WebSocket was opened by a page of this server (its Origin names our host)."""
    origin = request.headers.get("Origin")
    return origin is None or urlsplit(origin).netloc == request.host


class _Client:
    """One page: its WebSocket and a bounded queue of messages to send."""

    def __init__(self, ws: web.WebSocketResponse) -> None:
        self.ws = ws
        self.queue: deque[str] = deque()
        self.wake = asyncio.Event()

    def put(self, text: str) -> int:
        """Queue a message; 1 when the oldest was dropped to make room, else 0."""
        dropped = 0
        if len(self.queue) >= CLIENT_QUEUE:
            self.queue.popleft()
            dropped = 1
        self.queue.append(text)
        self.wake.set()
        return dropped

    async def send_all(self) -> None:
        """Send what is queued, as it comes, until the page goes."""
        while not self.ws.closed:
            await self.wake.wait()
            self.wake.clear()
            while self.queue:
                await self.ws.send_str(self.queue.popleft())
