"""``--mqtt``: the MQTT link as a Service of the ``sitl fly`` runner (bridge/run/service.py).

``MqttService.after_step(loop)`` runs after every physics step of a
``sitl.autopilot.flight.loop.FlightLoop``. When nothing is due it returns after a few
comparisons (no payload is built): the next due time on simulated time, the lengths
of the event lists, the mode and arming state, whether a command waits. When due it
builds the JSON payloads (bridge/mqtt/telemetry.py) of the loop's ground truth and
the autopilot's state and queues them on the ``MqttPublisher`` (bridge/mqtt/link.py), which
never blocks. Commands received (bridge/mqtt/commands.py) are applied here, on the
simulator's thread, at the next step, and answered on ``command/ack``.

What publishes when (rates in simulated time, ``--mqtt-rate KIND=HZ``):
position, attitude, velocity, airspeed, mode, mission, health at their rates; mode also
on every mode or arming change; mission and health also on every autopilot or world
event (a waypoint, a fault); every event once, as it happens. A kind at 0 Hz is off.
"""

import argparse
import logging
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from bridge.mqtt import telemetry as mqtt_telemetry
from bridge.mqtt.telemetry import Message
from bridge.mqtt.url import MqttConfig, default_vehicle, parse_mqtt_url
from sitl.cursor import EventCursor
from sitl.environment import atmosphere

if TYPE_CHECKING:  # aiomqtt and the autopilot load only when a service is made
    from bridge.mqtt.commands import Command
    from bridge.mqtt.link import MqttStats
    from sitl.autopilot.flight.loop import FlightLoop
    from sitl.autopilot.status import AutopilotEvent
    from sitl.sim.world import Event as WorldEvent

LOG = logging.getLogger("bridge.mqtt.link")
# Simulated times in payloads to the microsecond (the step is 4 ms: no float noise shown).
TIME_DECIMALS = 6
# A sample is due this close [s] before its time: the sum of 4 ms steps drifts from the
# sum of periods by float rounding (~1e-15 s per step), never by a microsecond.
DUE_TOLERANCE_S = 1e-6


class MqttService:
    """Telemetry out, commands in, for one FlightLoop (module docstring)."""

    def __init__(
        self,
        config: MqttConfig,
        rates_hz: Mapping[str, float] | None = None,
        **publisher_options: Any,
    ) -> None:
        """Start the publisher (it connects in the background) with ``rates_hz`` per kind.

        ``rates_hz`` None: mqtt_telemetry.DEFAULT_RATES_HZ; a kind at 0 Hz is off.
        ``publisher_options`` go to MqttPublisher (queue sizes, backoff, timeouts).
        """
        rates = dict(mqtt_telemetry.DEFAULT_RATES_HZ)
        for kind, hz in (rates_hz or {}).items():
            if kind not in rates:
                raise ValueError(f"MQTT rate: unknown kind {kind!r}")
            if not (math.isfinite(hz) and 0.0 <= hz <= mqtt_telemetry.MAX_RATE_HZ):
                raise ValueError(f"MQTT rate {kind}={hz}: must be in 0..250 Hz")
            rates[kind] = hz
        self.config = config
        self.rates_hz = rates
        self._periods = {kind: 1.0 / hz for kind, hz in rates.items() if hz > 0.0}
        self._next: dict[str, float] = {}
        self._next_due = -math.inf
        self._autopilot_events: EventCursor[AutopilotEvent] = EventCursor()
        self._world_events: EventCursor[WorldEvent] = EventCursor()
        self._reached = 0
        self._mode: Any = None
        self._armed: bool | None = None
        from bridge.mqtt.link import MqttPublisher

        self.publisher = MqttPublisher(config, **publisher_options).start()
        LOG.info("mqtt: publishing to %s/...", config.topic_root)

    def __repr__(self) -> str:
        """The service by its redacted URL (no password)."""
        return f"MqttService({self.config.redacted_url}, vehicle={self.config.vehicle!r})"

    @property
    def stats(self) -> "MqttStats":
        """The publisher's counters now."""
        return self.publisher.stats

    def after_step(self, loop: "FlightLoop") -> None:
        """Publish what is due at ``loop.time_s``, apply the commands that arrived."""
        t = loop.time_s
        autopilot = loop.autopilot
        if (
            t < self._next_due
            and not self._autopilot_events.has_new(autopilot.events)
            and not self._world_events.has_new(loop.world.events)
            and autopilot.mode is self._mode
            and autopilot.armed is self._armed
            and not self.publisher.has_commands
        ):
            return
        self._serve(loop, t)

    def close(self) -> None:
        """Flush what is queued, publish "offline", disconnect; log the counters."""
        stats = self.publisher.close()
        LOG.info(
            "mqtt: telemetry sent %d dropped %d, events sent %d dropped %d (%d not sent), "
            "commands %d refused %d, connections %d",
            stats.telemetry_sent,
            stats.telemetry_dropped,
            stats.events_sent,
            stats.events_dropped,
            stats.events_queued,
            stats.commands_received,
            stats.commands_refused,
            stats.connects,
        )

    # --- the work when something is due
    def _serve(self, loop: "FlightLoop", time_s: float) -> None:
        t = round(time_s, TIME_DECIMALS)
        for command in self.publisher.commands():
            self._apply(loop, command, t)
        autopilot = loop.autopilot
        changed = (
            {"mode"} if (autopilot.mode, autopilot.armed) != (self._mode, self._armed) else set()
        )
        self._mode, self._armed = autopilot.mode, autopilot.armed
        new_events = self._events(loop)
        if new_events:
            changed |= {"mission", "health"}
        for kind, period in self._periods.items():
            due = self._next.get(kind, t)
            is_due = t >= due - DUE_TOLERANCE_S
            if is_due or kind in changed:
                self._publish(kind, loop, t)
            if is_due:
                nxt = due + period
                self._next[kind] = nxt if nxt > t else t + period
        self._next_due = min(self._next.values(), default=math.inf)

    def _events(self, loop: "FlightLoop") -> int:
        """Publish the autopilot's and the world's new events; how many there were."""
        new = 0
        for e in self._autopilot_events.new(loop.autopilot.events):
            if e.kind == "reached":
                self._reached += 1
            t = round(e.time_s, TIME_DECIMALS)
            payload = mqtt_telemetry.event(t, "autopilot", e.kind, e.message, e.seq, e.numbers)
            self._send(mqtt_telemetry.EVENTS, payload, mqtt_telemetry.EVENTS_QOS)
            new += 1
        for w in self._world_events.new(loop.world.events):
            t = round(w.time_s, TIME_DECIMALS)
            payload = mqtt_telemetry.event(t, "world", w.kind, w.message, None, w.numbers)
            self._send(mqtt_telemetry.EVENTS, payload, mqtt_telemetry.EVENTS_QOS)
            new += 1
        return new

    def _send(self, kind: str, payload: Mapping[str, Any], qos: int) -> None:
        self.publisher.publish(Message(kind, mqtt_telemetry.encode(payload), qos=qos))

    def _publish(self, kind: str, loop: "FlightLoop", t: float) -> None:
        self._send(kind, _payload(kind, loop, t, self._reached), mqtt_telemetry.TELEMETRY_QOS)

    def _apply(self, loop: "FlightLoop", command: "Command", t: float) -> None:
        """Carry out one command now and answer it."""
        from bridge.mqtt import commands as mqtt_commands

        error = mqtt_commands.apply_command(loop, command, t, reason="MQTT command")
        if error is not None:
            LOG.warning("mqtt: %s", error)
        self.publisher.publish(
            Message(
                mqtt_telemetry.ACK,
                mqtt_commands.ack(command.name, command.request_id, t, error),
                qos=mqtt_telemetry.ACK_QOS,
            )
        )


def _payload(kind: str, loop: "FlightLoop", t: float, reached: int) -> dict[str, Any]:
    """The payload of one periodic kind from the loop's truth and autopilot now."""
    truth = loop.truth
    home = loop.home
    autopilot = loop.autopilot
    if kind == "position":
        ne = home.to_ne(truth.lat_deg, truth.lon_deg)
        return mqtt_telemetry.position(
            t, truth.lat_deg, truth.lon_deg, truth.alt_msl_m, home.alt_msl_m, ne
        )
    if kind == "attitude":
        return mqtt_telemetry.attitude(t, truth.quaternion, truth.angular_rate_body_radps)
    if kind == "velocity":
        return mqtt_telemetry.velocity(t, truth.velocity_ned_mps)
    if kind == "airspeed":
        cas = atmosphere.calibrated_airspeed_mps(truth.impact_pressure_pa)
        return mqtt_telemetry.airspeed(t, truth.true_airspeed_mps, cas, truth.wind_ned_mps)
    if kind == "mode":
        mode = autopilot.mode
        return mqtt_telemetry.mode(t, mode.name, int(mode), autopilot.armed)
    if kind == "mission":
        executor = autopilot.executor
        status = autopilot.status
        distance = None
        if status is not None and status.target is not None:
            north, east = home.to_ne(truth.lat_deg, truth.lon_deg)
            tn, te = status.target.target_ne_m
            distance = math.hypot(tn - north, te - east)
        return mqtt_telemetry.mission(
            t,
            items=len(autopilot.mission_items),
            current=None if executor is None else executor.current,
            reached=reached,
            complete=bool(executor is not None and executor.complete),
            target_distance_m=distance,
        )
    if kind == "health":
        sensors = loop.world.sensors
        faults: dict[str, list[str]] = {}
        if sensors is not None:
            for name, sensor in sensors.sensors.items():
                faults[name] = sorted({f.kind.value for f in sensor.faults if f.active(t)})
        engine_ok = not loop.world.simulation.environment.engine_failed
        return mqtt_telemetry.health(t, faults, bool(loop.estimate.gps_ok), engine_ok)
    raise ValueError(f"unknown telemetry kind {kind!r}")


# --- the command line of ``sitl fly``
def add_mqtt_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --mqtt, --mqtt-ca, --mqtt-cert, --mqtt-key, --mqtt-rate, --mqtt-vehicle."""
    group = parser.add_argument_group("MQTT telemetry (bridge/mqtt/telemetry.py)")
    group.add_argument(
        "--mqtt",
        metavar="URL",
        help="publish to mqtt[s]://[user[:pass]@]host[:port][/prefix] (default prefix sitl; "
        "a user without a password takes $SITL_MQTT_PASSWORD)",
    )
    group.add_argument("--mqtt-ca", metavar="FILE", help="CA certificate (PEM) of the broker")
    group.add_argument("--mqtt-cert", metavar="FILE", help="client certificate (PEM)")
    group.add_argument("--mqtt-key", metavar="FILE", help="client private key (PEM)")
    group.add_argument(
        "--mqtt-rate",
        metavar="KIND=HZ",
        action="append",
        default=[],
        help="rate of one kind in simulated time (0: off); kinds: "
        + ", ".join(f"{k} ({v:g})" for k, v in mqtt_telemetry.DEFAULT_RATES_HZ.items()),
    )
    group.add_argument(
        "--mqtt-vehicle",
        metavar="NAME",
        help=f"the vehicle's topic level (default {default_vehicle()}: vehicle<SYSID>)",
    )


def mqtt_service_from_args(
    args: argparse.Namespace, sysid: int | None = None
) -> MqttService | None:
    """The service of the parsed ``--mqtt*`` options (None without --mqtt); ValueError if bad.

    The vehicle is ``--mqtt-vehicle`` or ``vehicle<sysid>`` (``sysid`` None: ``--sysid``
    if the parser has it, else 1).
    """
    if sysid is None:
        sysid = getattr(args, "sysid", None) or 1
    if args.mqtt is None:
        others: Sequence[str] = [
            name
            for name, value in (
                ("--mqtt-ca", args.mqtt_ca),
                ("--mqtt-cert", args.mqtt_cert),
                ("--mqtt-key", args.mqtt_key),
                ("--mqtt-vehicle", args.mqtt_vehicle),
            )
            if value is not None
        ] + (["--mqtt-rate"] if args.mqtt_rate else [])
        if others:
            raise ValueError(f"{', '.join(others)} without --mqtt URL")
        return None
    config = parse_mqtt_url(
        args.mqtt,
        vehicle=args.mqtt_vehicle or default_vehicle(sysid),
        ca_file=args.mqtt_ca,
        cert_file=args.mqtt_cert,
        key_file=args.mqtt_key,
    )
    rates = mqtt_telemetry.parse_rates(args.mqtt_rate)
    return MqttService(config, rates)
