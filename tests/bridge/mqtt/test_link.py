"""The MQTT link (bridge/mqtt/link.py) against a real mosquitto: TLS with a test CA, a refused
login, bad commands answered, the queues' bounds while no broker listens."""

import argparse
import json
import logging
import time

import pytest
from mosquitto import Broker, Listener, free_port, make_test_ca, wait_for

from bridge.mqtt.link import MqttPublisher
from bridge.mqtt.service import add_mqtt_arguments, mqtt_service_from_args
from bridge.mqtt.telemetry import EVENTS_QOS, Message
from bridge.mqtt.url import parse_mqtt_url

pytestmark = pytest.mark.process  # real mosquitto brokers

SECRET = "pa55-w0rd-never-logged"


def position(i: int) -> Message:
    return Message("position", json.dumps({"t_s": i * 0.1, "i": i}))


@pytest.fixture
def tls_broker(tmp_path):
    files = make_test_ca(tmp_path / "pki")
    broker = Broker(tmp_path / "broker", tls=files, require_certificate=True)
    with broker:
        yield broker, files


def test_telemetry_over_tls_with_a_test_ca_and_client_certificates(tls_broker):
    broker, files = tls_broker
    listener = Listener(broker, ["sitl/#"], tls=files)
    listener.wait_subscribed()
    config = parse_mqtt_url(
        f"mqtts://localhost:{broker.port}/sitl",
        ca_file=files.ca,
        cert_file=files.client_cert,
        key_file=files.client_key,
    )
    publisher = MqttPublisher(config).start()
    try:
        assert publisher.wait_connected(10), publisher.stats.last_error
        for i in range(20):
            publisher.publish(position(i))
        heard = wait_for(
            lambda: len(listener.heard("/position")) == 20 and listener.heard("/position"),
            10,
            "20 positions over TLS",
        )
        assert [m.payload["i"] for m in heard] == list(range(20))
        assert listener.heard("/status")[0].payload == {"state": "online", "vehicle": "vehicle1"}
    finally:
        stats = publisher.close()
        listener.close()
    assert stats.telemetry_sent == 20
    assert stats.telemetry_dropped == 0


def test_tls_refuses_a_broker_the_ca_did_not_sign_and_a_client_without_certificate(
    tls_broker, tmp_path
):
    broker, files = tls_broker
    other = make_test_ca(tmp_path / "other-pki")
    config = parse_mqtt_url(
        f"mqtts://localhost:{broker.port}",
        ca_file=other.ca,
        cert_file=files.client_cert,
        key_file=files.client_key,
    )
    publisher = MqttPublisher(config, backoff_initial_s=0.05, backoff_max_s=0.2).start()
    try:
        error = wait_for(lambda: publisher.stats.last_error, 10, "a TLS error")
        assert "certificate verify failed" in error
        assert not publisher.connected
    finally:
        publisher.close()
    # the broker requires a client certificate: without one, no connection
    no_cert = parse_mqtt_url(f"mqtts://localhost:{broker.port}", ca_file=files.ca)
    publisher = MqttPublisher(no_cert, backoff_initial_s=0.05, backoff_max_s=0.2).start()
    try:
        wait_for(lambda: publisher.stats.last_error, 10, "a refusal without a certificate")
        assert publisher.stats.connects == 0
    finally:
        publisher.close()


def test_a_bad_password_is_refused_clearly_and_never_logged(tmp_path, caplog, capsys):
    caplog.set_level(logging.DEBUG)  # paho's packet log included
    broker = Broker(tmp_path, users={"sim": "the-right-one"})
    with broker:
        config = parse_mqtt_url(f"mqtt://sim:{SECRET}@127.0.0.1:{broker.port}/sitl")
        publisher = MqttPublisher(config, backoff_initial_s=0.05, backoff_max_s=0.2).start()
        try:
            error = wait_for(lambda: publisher.stats.last_error, 10, "the refusal")
            for i in range(5):  # publishing goes on, into the queue
                publisher.publish(position(i))
            wait_for(
                lambda: publisher.stats.connects == 0 and len(caplog.records) > 3, 10, "retries"
            )
        finally:
            stats = publisher.close()
    assert "the broker refused the login of user 'sim'" in error
    assert "Not authorized" in error
    assert stats.connects == 0
    assert stats.telemetry_queued == 5
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1, "the same refusal is logged once, not at every retry"
    assert "mqtt://sim:***@127.0.0.1" in errors[0].getMessage()
    out = capsys.readouterr()
    everything = caplog.text + out.out + out.err + repr(config) + repr(publisher) + repr(stats)
    assert SECRET not in everything
    assert "sim:***@" in repr(publisher)


def test_a_bad_command_is_answered_with_its_error(tmp_path):
    with Broker(tmp_path) as broker:
        listener = Listener(broker, ["sitl/vehicle1/command/ack"])
        listener.wait_subscribed()
        publisher = MqttPublisher(parse_mqtt_url(f"mqtt://127.0.0.1:{broker.port}")).start()
        try:
            assert publisher.wait_connected(10)
            listener.publish("sitl/vehicle1/command", b"\x00garbage")
            listener.publish("sitl/vehicle1/command", {"command": "mode", "mode": "X", "id": 4})
            listener.publish("sitl/vehicle1/command", {"command": "rtl", "id": 5})
            acks = wait_for(
                lambda: len(listener.heard()) >= 2 and listener.heard(), 10, "two answers"
            )
            waiting = wait_for(publisher.commands, 10, "the good command")
        finally:
            stats = publisher.close()
            listener.close()
    assert acks[0].payload["ok"] is False
    assert "not JSON" in acks[0].payload["error"]
    assert acks[1].payload == {
        "ok": False,
        "command": None,
        "id": 4,
        "error": acks[1].payload["error"],
    }
    assert "unknown mode 'X'" in acks[1].payload["error"]
    assert [(c.name, c.request_id) for c in waiting] == [("mode", 5)]
    assert (stats.commands_received, stats.commands_refused) == (1, 2)


def test_payloads_that_escaped_the_parser_are_answered_and_the_session_stays(tmp_path):
    """Issue 13 defect 4: a 400-digit integer and 2,000 nested brackets, in a loop."""
    with Broker(tmp_path) as broker:
        listener = Listener(broker, ["sitl/vehicle1/command/ack"])
        listener.wait_subscribed()
        publisher = MqttPublisher(parse_mqtt_url(f"mqtt://127.0.0.1:{broker.port}")).start()
        try:
            assert publisher.wait_connected(10)
            for _ in range(5):
                listener.publish(
                    "sitl/vehicle1/command",
                    b'{"command": "wind", "speed_mps": ' + b"9" * 400 + b', "from_deg": 0}',
                )
                listener.publish("sitl/vehicle1/command", b"[" * 2000 + b"]" * 2000)
            listener.publish("sitl/vehicle1/command", {"command": "rtl", "id": 5})
            acks = wait_for(lambda: len(listener.heard()) >= 10 and listener.heard(), 10, "acks")
            waiting = wait_for(publisher.commands, 10, "the good command")
            stats = publisher.stats
        finally:
            publisher.close()
            listener.close()
    assert [a.payload["ok"] for a in acks[:10]] == [False] * 10
    assert "float range" in acks[0].payload["error"]
    assert "nested too deeply" in acks[1].payload["error"]
    assert [(c.name, c.request_id) for c in waiting] == [("mode", 5)]  # (rtl: mode RTL)
    assert (stats.connects, stats.commands_refused) == (1, 10)


def test_without_a_broker_publish_never_blocks_and_drops_the_oldest_telemetry():
    port = free_port()  # nobody listens there
    publisher = MqttPublisher(
        parse_mqtt_url(f"mqtt://127.0.0.1:{port}"),
        telemetry_queue=100,
        event_queue=30,
        backoff_initial_s=0.05,
    ).start()
    try:
        start = time.perf_counter()
        for i in range(1000):
            publisher.publish(position(i))
        for i in range(50):
            publisher.publish(Message("events", json.dumps({"e": i}), qos=EVENTS_QOS))
        per_publish_s = (time.perf_counter() - start) / 1050
        error = wait_for(lambda: publisher.stats.last_error, 10, "connection refused")
        stats = publisher.stats
    finally:
        closed = publisher.close(timeout_s=2.0)
    assert "Connection refused" in error or "refused" in error.lower()
    assert (stats.telemetry_queued, stats.telemetry_dropped) == (100, 900)
    assert (stats.events_queued, stats.events_dropped) == (30, 20)
    assert closed.events_queued == 30  # not delivered: the close says so
    print(f"publish() without a broker: {per_publish_s * 1e6:.1f} us per message")


def test_the_fly_options_make_a_tls_service(tls_broker):
    broker, files = tls_broker
    listener = Listener(broker, ["fleet/+/status"], tls=files)
    listener.wait_subscribed()
    parser = argparse.ArgumentParser()
    add_mqtt_arguments(parser)
    args = parser.parse_args(
        [
            *("--mqtt", f"mqtts://localhost:{broker.port}/fleet"),
            *("--mqtt-ca", str(files.ca), "--mqtt-cert", str(files.client_cert)),
            *("--mqtt-key", str(files.client_key)),
        ]
    )
    service = mqtt_service_from_args(args, sysid=7)
    try:
        assert service.publisher.wait_connected(10), service.stats.last_error
        online = wait_for(lambda: listener.heard("/status"), 10, "online")
    finally:
        service.close()
        listener.close()
    assert online[0].topic == "fleet/vehicle7/status"
    assert online[0].payload == {"state": "online", "vehicle": "vehicle7"}
