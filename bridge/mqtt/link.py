"""The MQTT link: an aiomqtt client in its own thread, fed by the simulator through queues.

The simulator's loop is synchronous and never waits on the broker. ``publish(message)``
puts a message into one of two bounded queues and returns in microseconds:

- telemetry (QoS 0): when full, the OLDEST message is dropped (``telemetry_dropped``);
  while the broker is away every new sample pushes out the oldest one;
- reliable (QoS 1: events, command answers): large; kept while the broker is away and
  published after the reconnect, each taken off the queue only once the broker has
  acknowledged it (so a message may arrive twice, never not at all, while the queue
  holds it; beyond ``event_queue`` the oldest is dropped, ``events_dropped``).

The link thread runs one asyncio loop: connect (the last will: ``status`` "offline",
retained) -> publish ``status`` "online" (retained) -> subscribe to ``command`` ->
send and receive in a TaskGroup until the broker goes away -> wait (exponential
backoff, ``backoff_initial_s`` doubling up to ``backoff_max_s``) -> connect again.
Commands are parsed here (bridge/mqtt/commands.py): a bad one is answered at once on
``command/ack`` (whatever the payload: the session stays up); a good one waits in
``commands()`` for the simulator's next step.
``close()`` flushes what is queued (bounded by its timeout), publishes "offline" and
disconnects. The password is never logged: messages name ``config.redacted_url``.
"""

import asyncio
import contextlib
import logging
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

import aiomqtt
from aiomqtt.exceptions import MqttConnectError

from bridge.mqtt import commands as mqtt_commands
from bridge.mqtt import telemetry as mqtt_telemetry
from bridge.mqtt.commands import Command, CommandError
from bridge.mqtt.telemetry import Message
from bridge.mqtt.url import MqttConfig

LOG = logging.getLogger("bridge.mqtt.link")

# Queue bounds [messages]: telemetry holds ~6 s of the default rates (41 msg/s);
# events are rare (mode changes, waypoints, faults): 10000 is hours of them.
DEFAULT_TELEMETRY_QUEUE = 256
DEFAULT_EVENT_QUEUE = 10_000
DEFAULT_COMMAND_QUEUE = 100
# Reconnect backoff [s]: first retry soon, doubling to a few seconds.
DEFAULT_BACKOFF_INITIAL_S = 0.1
DEFAULT_BACKOFF_MAX_S = 2.0
# Broker round-trip bound [s] (CONNACK, PUBACK, SUBACK) and MQTT keepalive [s].
DEFAULT_TIMEOUT_S = 5.0
DEFAULT_KEEPALIVE_S = 10
DEFAULT_CLOSE_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class MqttStats:
    """Counters of the link at one moment (messages unless named)."""

    connected: bool
    connects: int  # successful connections (1 + reconnects)
    telemetry_sent: int
    telemetry_dropped: int  # pushed out of the full queue, or lost in a failed publish
    telemetry_queued: int
    events_sent: int  # reliable messages acknowledged by the broker
    events_dropped: int
    events_queued: int
    commands_received: int  # understood and handed to the simulator
    commands_refused: int  # answered with an error
    last_error: str | None  # the last connection error (no credentials in it)


class MqttPublisher:
    """The broker link of one vehicle (module docstring); ``start()``, then ``publish``."""

    def __init__(
        self,
        config: MqttConfig,
        *,
        telemetry_queue: int = DEFAULT_TELEMETRY_QUEUE,
        event_queue: int = DEFAULT_EVENT_QUEUE,
        command_queue: int = DEFAULT_COMMAND_QUEUE,
        backoff_initial_s: float = DEFAULT_BACKOFF_INITIAL_S,
        backoff_max_s: float = DEFAULT_BACKOFF_MAX_S,
        timeout_s: float = DEFAULT_TIMEOUT_S,
        keepalive_s: int = DEFAULT_KEEPALIVE_S,
        client_id: str | None = None,
    ) -> None:
        """Set up the queues; nothing connects before ``start()``."""
        if telemetry_queue < 1 or event_queue < 1 or command_queue < 1:
            raise ValueError("MQTT queue sizes must be >= 1")
        if not 0.0 < backoff_initial_s <= backoff_max_s:
            raise ValueError("MQTT backoff: need 0 < initial <= max [s]")
        self.config = config
        self.backoff_initial_s = backoff_initial_s
        self.backoff_max_s = backoff_max_s
        self.timeout_s = timeout_s
        self.keepalive_s = keepalive_s
        self.client_id = client_id or f"sitl-{config.vehicle}-{id(self):x}"
        self._topics = {
            kind: config.topic(kind)
            for kind in (
                *mqtt_telemetry.KINDS_PERIODIC,
                mqtt_telemetry.EVENTS,
                mqtt_telemetry.STATUS,
                mqtt_telemetry.ACK,
            )
        }
        self._lock = threading.Lock()
        self._telemetry: deque[Message] = deque()
        self._telemetry_max = telemetry_queue
        self._reliable: deque[Message] = deque()
        self._reliable_max = event_queue
        self._commands: deque[Command] = deque()
        self._command_max = command_queue
        self._counts = dict.fromkeys(
            (
                "connects",
                "telemetry_sent",
                "telemetry_dropped",
                "events_sent",
                "events_dropped",
                "commands_received",
                "commands_refused",
            ),
            0,
        )
        self._last_error: str | None = None
        self._connected = threading.Event()
        self._closing = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._wake: asyncio.Event | None = None
        self._stop: asyncio.Event | None = None
        self._wake_pending = False
        self._ready = threading.Event()
        self._thread = threading.Thread(
            target=self._thread_main, name=f"mqtt-{config.vehicle}", daemon=True
        )

    def __repr__(self) -> str:
        """The link by its redacted URL (no password)."""
        return f"MqttPublisher({self.config.redacted_url}, vehicle={self.config.vehicle!r})"

    # --- the simulator's side (any thread, never blocks on the broker)
    def start(self) -> "MqttPublisher":
        """Start the link thread (it connects in the background); returns self."""
        self._thread.start()
        self._ready.wait()
        return self

    def publish(self, message: Message) -> None:
        """Queue ``message`` (QoS 0: telemetry queue, else the reliable queue); never blocks."""
        with self._lock:
            if message.qos == 0:
                queue, bound, dropped = self._telemetry, self._telemetry_max, "telemetry_dropped"
            else:
                queue, bound, dropped = self._reliable, self._reliable_max, "events_dropped"
            if len(queue) >= bound:
                queue.popleft()
                self._counts[dropped] += 1
            queue.append(message)
        self._poke()

    def commands(self) -> list[Command]:
        """The commands received since the last call, oldest first."""
        out = []
        while self._commands:
            out.append(self._commands.popleft())
        return out

    @property
    def has_commands(self) -> bool:
        """Whether a command is waiting (cheap: for the simulator's every step)."""
        return bool(self._commands)

    @property
    def connected(self) -> bool:
        """Whether the broker is connected now."""
        return self._connected.is_set()

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s of wall time] for a connection; whether there is one."""
        return self._connected.wait(timeout_s)

    @property
    def stats(self) -> MqttStats:
        """The counters now."""
        with self._lock:
            return MqttStats(
                connected=self._connected.is_set(),
                telemetry_queued=len(self._telemetry),
                events_queued=len(self._reliable),
                last_error=self._last_error,
                **self._counts,
            )

    def close(self, timeout_s: float = DEFAULT_CLOSE_TIMEOUT_S) -> MqttStats:
        """Flush the queues (for at most ``timeout_s`` [s]), say "offline", disconnect."""
        self._closing = True
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and self._thread.is_alive():
            with contextlib.suppress(RuntimeError):  # the loop has just ended
                loop.call_soon_threadsafe(stop.set)
            self._poke()
            self._thread.join(timeout_s)
        return self.stats

    def _poke(self) -> None:
        """Wake the sender (once until it runs)."""
        if self._wake_pending or self._loop is None or self._wake is None:
            return
        self._wake_pending = True
        with contextlib.suppress(RuntimeError):  # the loop has ended (closed)
            self._loop.call_soon_threadsafe(self._wake.set)

    # --- the link thread
    def _thread_main(self) -> None:
        asyncio.run(self._main())

    def _client(self) -> aiomqtt.Client:
        c = self.config
        will = aiomqtt.Will(
            self._topics[mqtt_telemetry.STATUS],
            mqtt_telemetry.encode(mqtt_telemetry.status("offline", c.vehicle)),
            qos=mqtt_telemetry.STATUS_QOS,
            retain=True,
        )
        tls = None
        if c.tls:
            tls = aiomqtt.TLSParameters(
                ca_certs=str(c.ca_file) if c.ca_file else None,
                certfile=str(c.cert_file) if c.cert_file else None,
                keyfile=str(c.key_file) if c.key_file else None,
            )
        return aiomqtt.Client(
            c.host,
            c.port,
            username=c.username,
            password=c.password,
            identifier=self.client_id,
            will=will,
            tls_params=tls,
            timeout=self.timeout_s,
            keepalive=self.keepalive_s,
            logger=logging.getLogger("bridge.mqtt.link.client"),
        )

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._wake = asyncio.Event()
        self._stop = asyncio.Event()
        self._ready.set()
        backoff = self.backoff_initial_s
        while not self._closing:
            try:
                async with self._client() as client:
                    backoff = self.backoff_initial_s
                    await self._serve(client)
                    if self._closing:
                        await self._say(client, "offline")
            except* aiomqtt.MqttError as group:
                self._on_error(group.exceptions[0])
            except* Exception as group:  # never let the link thread die: report, retry
                LOG.exception("mqtt: unexpected error", exc_info=group.exceptions[0])
                self._on_error(group.exceptions[0])
            finally:
                self._connected.clear()
            if self._closing:
                break
            try:
                async with asyncio.timeout(backoff):
                    await self._stop.wait()
            except TimeoutError:
                pass
            backoff = min(2.0 * backoff, self.backoff_max_s)

    def _on_connect(self) -> None:
        with self._lock:
            self._counts["connects"] += 1
            again = self._counts["connects"] > 1
        self._last_error = None
        self._connected.set()
        LOG.info(
            "mqtt: %s %s", "reconnected to" if again else "connected to", self.config.redacted_url
        )

    def _on_error(self, error: BaseException) -> None:
        text = f"{type(error).__name__}: {error}"
        if isinstance(error, MqttConnectError):
            who = f"the login of user {self.config.username!r}" if self.config.username else "us"
            text = f"the broker refused {who} (check the user name and password): {error}"
        if text != self._last_error:
            level = logging.ERROR if self._counts["connects"] == 0 else logging.WARNING
            LOG.log(level, "mqtt: %s: %s (retrying)", self.config.redacted_url, text)
        self._last_error = text

    async def _say(self, client: aiomqtt.Client, state: str) -> None:
        payload = mqtt_telemetry.encode(mqtt_telemetry.status(state, self.config.vehicle))
        await client.publish(
            self._topics[mqtt_telemetry.STATUS], payload, qos=mqtt_telemetry.STATUS_QOS, retain=True
        )

    async def _serve(self, client: aiomqtt.Client) -> None:
        """Publish and receive until the broker goes away (MqttError) or we close."""
        await self._say(client, "online")
        await client.subscribe(
            self.config.topic(mqtt_telemetry.COMMAND), qos=mqtt_telemetry.COMMAND_QOS
        )
        self._on_connect()  # connected: online said and listening for commands
        async with asyncio.TaskGroup() as tasks:
            receiver = tasks.create_task(self._receive(client))
            await self._send(client)
            receiver.cancel()

    async def _send(self, client: aiomqtt.Client) -> None:
        """Drain the queues (reliable first) whenever poked; return when closing and empty."""
        assert self._wake is not None
        while True:
            self._wake_pending = False
            self._wake.clear()
            while True:
                with self._lock:
                    message = self._reliable[0] if self._reliable else None
                if message is not None:
                    await client.publish(
                        self._topic(message), message.payload, message.qos, message.retain
                    )
                    with self._lock:
                        if self._reliable and self._reliable[0] is message:
                            self._reliable.popleft()
                        self._counts["events_sent"] += 1
                    continue
                with self._lock:
                    message = self._telemetry.popleft() if self._telemetry else None
                if message is None:
                    break
                try:
                    await client.publish(
                        self._topic(message), message.payload, message.qos, message.retain
                    )
                except BaseException:
                    with self._lock:
                        self._counts["telemetry_dropped"] += 1
                    raise
                with self._lock:
                    self._counts["telemetry_sent"] += 1
            if self._closing:
                return
            await self._wake.wait()

    def _topic(self, message: Message) -> str:
        topic = self._topics.get(message.kind)
        if topic is None:
            topic = self._topics[message.kind] = self.config.topic(message.kind)
        return topic

    async def _receive(self, client: aiomqtt.Client) -> None:
        """Parse each command: refuse a bad one at once, queue a good one for the simulator."""
        async for message in client.messages:
            self._on_command(message.payload)

    def _on_command(self, payload: Any) -> None:
        raw = payload if isinstance(payload, bytes | str) else bytes(payload or b"")
        try:
            command = mqtt_commands.parse_command(raw)
        except CommandError as error:
            self._refuse(None, error.request_id, str(error))
            return
        except Exception as error:  # a parser bug must not end the session: answer it
            LOG.exception("mqtt: command parser failed")
            self._refuse(None, None, f"command not understood ({type(error).__name__})")
            return
        if len(self._commands) >= self._command_max:
            self._refuse(command.name, command.request_id, "too many commands waiting")
            return
        self._commands.append(command)
        with self._lock:
            self._counts["commands_received"] += 1

    def _refuse(self, name: str | None, request_id: Any, error: str) -> None:
        LOG.warning("mqtt: command refused: %s", error)
        with self._lock:
            self._counts["commands_refused"] += 1
        self.publish(
            Message(
                mqtt_telemetry.ACK,
                mqtt_commands.ack(name, request_id, None, error),
                qos=mqtt_telemetry.ACK_QOS,
            )
        )
