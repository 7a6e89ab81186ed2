"""MqttService on a real FlightLoop against a real mosquitto: rates and payloads, commands
(and the ACL that guards them), a refused login, the broker killed and restarted mid-flight.

The c172 starts trimmed 300 m above Albuquerque (KABQ) and flies a 2-waypoint mission on
ground truth (sensors fitted: their health is published), as fast as the machine goes;
the test steps the loop and the service itself and waits on what the broker delivers.
"""

import argparse
import itertools
import logging
import math
import time

import pytest
from mosquitto import Broker, Listener, wait_for

from bridge.mqtt.service import MqttService, add_mqtt_arguments, mqtt_service_from_args
from bridge.mqtt.url import parse_mqtt_url
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.modes import Mode
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

C172 = load_aircraft("c172")
FIELD_M = 1632.0  # KABQ, 5355 ft
HOME = LocalFrame(35.0844, -106.6504, FIELD_M)
ALT_REL_M = 300.0
STEPS_PER_CHUNK = 25  # 0.1 s of simulated time at 250 Hz
WALL_TIMEOUT_S = 20.0
ACL = """\
user sim
topic write sitl/#
topic read sitl/+/command

user op
topic readwrite sitl/#

user viewer
topic read sitl/#
"""
USERS = {"sim": "sim-pw", "op": "op-pw", "viewer": "viewer-pw"}


def make_loop(seed: int = 1) -> FlightLoop:
    cruise = trim(
        C172,
        Environment(),
        alt_m=FIELD_M + ALT_REL_M,
        airspeed_mps=50.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    config = WorldConfig(
        aircraft=C172, environment=Environment(ground_alt_m=FIELD_M), start=cruise.state, seed=seed
    )
    mission = [
        MissionItem.waypoint(*HOME.to_geodetic(north, east), ALT_REL_M)
        for north, east in ((6000.0, 0.0), (6000.0, 6000.0))
    ]
    return FlightLoop(config, mission, use_truth=True, home=HOME)


class Flight:
    """A loop and its service, stepped by the test; ``fly_until`` keeps flying while waiting."""

    def __init__(self, loop: FlightLoop, service: MqttService) -> None:
        self.loop = loop
        self.service = service
        self.service_s = 0.0  # wall time spent in after_step
        self.service_max_s = 0.0
        self.calls = 0

    def fly(self, seconds: float) -> None:
        end = self.loop.time_s + seconds - 1e-9
        while self.loop.time_s < end:
            self._step()

    def fly_drained(self, seconds: float) -> None:
        """Fly ``seconds``, waiting after each simulated second until the telemetry queue is
        empty: the broker keeps up however slow the machine, so nothing is dropped."""
        end = self.loop.time_s + seconds - 1e-9
        while self.loop.time_s < end:
            self.fly(min(1.0, end - self.loop.time_s + 1e-9))
            wait_for(
                lambda: self.service.stats.telemetry_queued == 0,
                WALL_TIMEOUT_S,
                "the telemetry queue drained",
            )

    def fly_until(self, condition, what: str, timeout_s: float = WALL_TIMEOUT_S):
        deadline = time.monotonic() + timeout_s
        while True:
            value = condition()
            if value:
                return value
            if time.monotonic() > deadline:
                raise AssertionError(f"no {what} within {timeout_s} s (t = {self.loop.time_s} s)")
            for _ in range(STEPS_PER_CHUNK):
                self._step()

    def _step(self) -> None:
        assert self.loop.step(), self.loop.error
        start = time.perf_counter()
        self.service.after_step(self.loop)
        spent = time.perf_counter() - start
        self.service_s += spent
        self.service_max_s = max(self.service_max_s, spent)
        self.calls += 1


def answered(listener: Listener, request_id):
    return [m.payload for m in listener.heard("/command/ack") if m.payload.get("id") == request_id]


POSITION_KEYS = {"t_s", "lat_deg", "lon_deg", "alt_msl_m", "alt_rel_m", "north_m", "east_m"}
SCHEMA = {
    "position": POSITION_KEYS,
    "attitude": {"t_s", "roll_deg", "pitch_deg", "heading_deg", "p_degps", "q_degps", "r_degps"},
    "velocity": {
        "t_s",
        "vn_mps",
        "ve_mps",
        "vd_mps",
        "ground_speed_mps",
        "course_deg",
        "climb_mps",
    },
    "airspeed": {"t_s", "true_mps", "calibrated_mps", "wind_n_mps", "wind_e_mps", "wind_d_mps"},
    "mode": {"t_s", "mode", "mode_number", "armed"},
    "mission": {"t_s", "items", "current", "reached", "complete", "target_distance_m"},
}


def test_rates_and_payloads_as_configured(tmp_path, capsys):
    with Broker(tmp_path) as broker:
        listener = Listener(broker, ["sitl/#"])
        listener.wait_subscribed()
        parser = argparse.ArgumentParser()
        add_mqtt_arguments(parser)
        args = parser.parse_args(
            [
                *("--mqtt", f"mqtt://127.0.0.1:{broker.port}/sitl", "--mqtt-vehicle", "c172"),
                *("--mqtt-rate", "position=20", "--mqtt-rate", "airspeed=2"),
                *("--mqtt-rate", "health=0"),
            ]
        )
        service = mqtt_service_from_args(args)
        loop = make_loop()
        flight = Flight(loop, service)
        try:
            assert service.publisher.wait_connected(10)
            flight.fly_drained(20.0)
        finally:
            service.close()
        stats = service.stats
        counts = {"position": 400, "attitude": 200, "velocity": 200, "airspeed": 40, "mode": 20}
        total = stats.telemetry_sent
        wait_for(lambda: len(listener.heard()) >= total + 2, 20, f"{total} messages + 2 status")
        listener.close()
    assert stats.telemetry_dropped == 0
    assert abs(total - (sum(counts.values()) + 20)) <= 6  # mission at 1 Hz; 6 kinds +- 1
    heard = {kind: listener.heard(f"/c172/{kind}") for kind in SCHEMA}
    assert not listener.heard("/health")  # 0 Hz: off
    for kind, keys in SCHEMA.items():
        assert heard[kind], kind
        for message in heard[kind]:
            assert set(message.payload) == keys, kind
            assert not message.retain
    measured = {}
    for kind, n in counts.items():
        times = [m.payload["t_s"] for m in heard[kind]]
        assert abs(len(times) - n) <= 1, (kind, len(times))
        assert times == sorted(times)
        rate = (len(times) - 1) / (times[-1] - times[0])
        measured[kind] = rate
        configured = n / 20.0
        assert rate == pytest.approx(configured, rel=0.01), kind
        gaps = [b - a for a, b in itertools.pairwise(times)]
        # each on the first step at or after its time on the period's grid: within 4 ms
        assert all(abs(g - 1.0 / configured) <= 0.004 + 1e-6 for g in gaps), kind
    # the numbers are the flight's: level at 300 m, 50 m/s, heading north to waypoint 0
    last = heard["position"][-1].payload
    assert last["alt_rel_m"] == pytest.approx(ALT_REL_M, abs=15.0)
    assert last["north_m"] == pytest.approx(20.0 * 50.0, rel=0.05)
    assert heard["airspeed"][-1].payload["true_mps"] == pytest.approx(50.0, abs=2.0)
    assert heard["attitude"][-1].payload["heading_deg"] % 360 == pytest.approx(0.0, abs=3.0) or (
        heard["attitude"][-1].payload["heading_deg"] == pytest.approx(360.0, abs=3.0)
    )
    assert heard["mode"][0].payload == {
        "t_s": 0.004,
        "mode": "AUTO",
        "mode_number": 10,
        "armed": True,
    }
    mission = heard["mission"][-1].payload
    assert (mission["items"], mission["current"], mission["complete"]) == (2, 0, False)
    assert mission["target_distance_m"] == pytest.approx(6000.0 - 1000.0, rel=0.05)
    status = listener.heard("/c172/status")
    assert [m.payload["state"] for m in status] == ["online", "offline"]
    per_call_us = flight.service_s / flight.calls * 1e6
    with capsys.disabled():
        print(
            "\nmqtt rates measured (Hz, simulated time): "
            + ", ".join(f"{k} {v:.3f}" for k, v in measured.items())
            + f"; after_step {per_call_us:.1f} us mean, {flight.service_max_s * 1e6:.0f} us max"
        )


@pytest.fixture
def acl_broker(tmp_path):
    with Broker(tmp_path, users=USERS, acl=ACL) as broker:
        yield broker


def test_commands_change_the_flight_and_the_acl_guards_them(acl_broker):
    broker = acl_broker
    op = Listener(broker, ["sitl/#"], user="op", password=USERS["op"])
    viewer = Listener(broker, ["sitl/#"], user="viewer", password=USERS["viewer"])
    op.wait_subscribed()
    viewer.wait_subscribed()
    url = f"mqtt://sim:{USERS['sim']}@127.0.0.1:{broker.port}"
    service = MqttService(parse_mqtt_url(url))
    loop = make_loop()
    flight = Flight(loop, service)
    topic = "sitl/vehicle1/command"
    try:
        flight.fly_until(lambda: op.heard("/status"), "online status")
        # a reader may not command: the broker drops it (and logs the denial)
        viewer.publish(topic, {"command": "fail", "fault": "engine", "id": "viewer"})
        op.publish(topic, {"command": "mode", "mode": "LOITER", "id": 1})
        (ack,) = flight.fly_until(lambda: answered(op, 1), "mode answer")
        assert ack["ok"] is True and ack["command"] == "mode"
        assert loop.autopilot.mode is Mode.LOITER
        flight.fly_until(
            lambda: [m for m in op.heard("/mode") if m.payload["mode"] == "LOITER"], "LOITER"
        )
        op.publish(topic, {"command": "rtl", "id": 2})
        flight.fly_until(lambda: answered(op, 2), "rtl answer")
        assert loop.autopilot.mode is Mode.RTL
        op.publish(topic, {"command": "fail", "fault": "gps-loss", "id": 3})
        flight.fly_until(lambda: answered(op, 3), "fail answer")
        health = flight.fly_until(
            lambda: [m for m in op.heard("/health") if m.payload["sensors"]["gps"]["faults"]],
            "gps fault in health",
        )
        assert health[0].payload["sensors"]["gps"] == {"ok": False, "faults": ["gps-loss"]}
        assert health[0].payload["sensors"]["barometer"] == {"ok": True, "faults": []}
        assert health[0].payload["engine_ok"] is True  # the viewer's command never came
        op.publish(topic, {"command": "wind", "speed_mps": 10, "from_deg": 270, "id": 4})
        flight.fly_until(lambda: answered(op, 4), "wind answer")
        wind = flight.fly_until(
            lambda: [
                m.payload
                for m in op.heard("/airspeed")
                if abs(m.payload["wind_e_mps"] - 10.0) < 0.1
            ],
            "10 m/s from the west",
        )[0]
        assert wind["wind_n_mps"] == pytest.approx(0.0, abs=0.1)
        op.publish(topic, b"{not json")
        bad = flight.fly_until(
            lambda: [m.payload for m in op.heard("/command/ack") if not m.payload["ok"]],
            "an error answer",
        )
        assert "not JSON" in bad[0]["error"]
        flight.fly(1.0)  # flies on
    finally:
        service.close()
        op.close()
        viewer.close()
    assert not answered(op, "viewer")
    assert not loop.world.simulation.environment.engine_failed
    assert "Denied PUBLISH from" in broker.log()
    modes = [e.message for e in loop.autopilot.events if e.kind == "mode"]
    assert any("LOITER" in m for m in modes) and any("RTL" in m for m in modes)
    events = [m.payload for m in op.heard("/events")]
    assert {"source": "world", "kind": "fault"}.items() <= next(
        e for e in events if "gps-loss" in e["message"]
    ).items()
    assert service.stats.commands_received == 4
    assert service.stats.commands_refused == 1


def test_a_refused_login_is_reported_and_the_flight_flies_on(acl_broker, caplog, capsys):
    caplog.set_level(logging.DEBUG)
    secret = "wrong-and-secret-pw"
    url = f"mqtt://sim:{secret}@127.0.0.1:{acl_broker.port}/sitl"
    service = MqttService(parse_mqtt_url(url), backoff_initial_s=0.05, backoff_max_s=0.2)
    loop = make_loop()
    flight = Flight(loop, service)
    try:
        error = flight.fly_until(lambda: service.stats.last_error, "the refusal")
        flight.fly(12.0)
    finally:
        service.close()
    stats = service.stats
    assert "refused the login of user 'sim'" in error
    assert loop.time_s >= 12.0 and not loop.ended
    assert stats.connects == 0
    assert stats.telemetry_dropped > 0  # 12 s x 36 msg/s > the 256 queued
    assert stats.telemetry_queued == 256
    out = capsys.readouterr()
    assert secret not in caplog.text + out.out + out.err + repr(service) + repr(service.config)
    assert [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR] == [
        f"mqtt: mqtt://sim:***@127.0.0.1:{acl_broker.port}/sitl: {error} (retrying)"
    ]


def test_broker_killed_and_restarted_mid_flight(tmp_path, capsys):
    broker = Broker(tmp_path).start()
    watcher = Listener(broker, ["sitl/#"], client_id="watcher", persistent=True)
    try:
        watcher.wait_subscribed()
        broker.wait_saved("watcher")  # its session survives a SIGKILL
        service = MqttService(
            parse_mqtt_url(f"mqtt://127.0.0.1:{broker.port}"),
            backoff_initial_s=0.1,
            backoff_max_s=2.0,
        )
        loop = make_loop()
        flight = Flight(loop, service)
        try:
            flight.fly_until(lambda: watcher.heard("/position"), "telemetry")
            flight.fly(2.0)
            broker.kill()
            killed_t = loop.time_s
            flight.fly_until(lambda: not service.publisher.connected, "the loss noticed")
            before = service.stats
            # the flight goes on; an event and a mode change happen while the broker is down
            loop.world.set_wind(5.0, 90.0)
            loop.autopilot.set_mode(Mode.LOITER, loop.time_s, reason="test, broker down")
            outage_event_t = loop.time_s
            flight.fly(15.0)  # 15 s x 36 msg/s: more than the queue holds
            during = service.stats
            restart_wall = time.monotonic()
            restarted_t = loop.time_s
            broker.start()
            flight.fly_until(lambda: service.publisher.connected, "reconnect")
            reconnect_s = time.monotonic() - restart_wall
            flight.fly_until(
                lambda: [m for m in watcher.heard("/events") if "LOITER" in m.payload["message"]],
                "the outage's mode event",
            )
            flight.fly_until(
                lambda: [m for m in watcher.heard("/position") if m.payload["t_s"] > restarted_t],
                "telemetry after the restart",
            )
            flight.fly(1.0)
        finally:
            service.close()
        stats = service.stats
        wait_for(lambda: watcher.heard("/status")[-1].payload["state"] == "offline", 10, "offline")
    finally:
        watcher.close()
        broker.stop()
    assert not loop.ended
    assert stats.connects == 2
    assert during.telemetry_dropped > before.telemetry_dropped
    assert during.telemetry_queued == 256
    events = watcher.heard("/events")
    outage = [m for m in events if killed_t - 1e-6 <= m.payload["t_s"] < restarted_t]
    kinds = {(m.payload["source"], m.payload["kind"]) for m in outage}
    assert {("world", "fault"), ("autopilot", "mode")} <= kinds, (
        killed_t,
        restarted_t,
        [(m.payload, m.wall_s - restart_wall) for m in events],
    )
    assert all(m.wall_s > restart_wall for m in outage)  # delivered after the reconnect
    loiter = next(m.payload for m in outage if "LOITER" in m.payload["message"])
    assert loiter["t_s"] == pytest.approx(outage_event_t, abs=0.01)
    status = [m.payload["state"] for m in watcher.heard("/status")]
    assert status[0] == "online" and status.count("online") >= 2 and status[-1] == "offline"
    positions = [m.payload["t_s"] for m in watcher.heard("/position")]
    assert max(positions) > restarted_t
    with capsys.disabled():
        print(
            f"\nmqtt broker outage: reconnect {reconnect_s:.2f} s after restart, "
            f"telemetry dropped {stats.telemetry_dropped} (during {restarted_t - killed_t:.1f} s "
            f"of simulated outage), events delivered after it {len(outage)}, "
            f"events dropped {stats.events_dropped}"
        )
    assert math.isfinite(reconnect_s)
