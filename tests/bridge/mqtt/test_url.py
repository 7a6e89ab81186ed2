"""The MQTT URL, rates, commands and payloads: parsing and refusals (no broker needed)."""

import argparse
import json
import math

import pytest

from bridge.mqtt import telemetry as mqtt_telemetry
from bridge.mqtt.commands import CommandError, FaultCommand, ModeCommand, WindCommand, parse_command
from bridge.mqtt.service import add_mqtt_arguments, mqtt_service_from_args
from bridge.mqtt.url import PASSWORD_ENV, MqttConfig, parse_mqtt_url
from sitl.autopilot.modes import Mode


def test_a_full_url_gives_host_port_user_password_and_prefix():
    c = parse_mqtt_url("mqtt://sim:s%40cret@broker.example:1884/fleet/sitl", environ={})
    assert (c.host, c.port, c.tls) == ("broker.example", 1884, False)
    assert (c.username, c.password) == ("sim", "s@cret")
    assert c.prefix == "fleet/sitl"
    assert c.vehicle == "vehicle1"
    assert c.topic("position") == "fleet/sitl/vehicle1/position"


def test_defaults_port_1883_or_8883_and_prefix_sitl():
    c = parse_mqtt_url("mqtt://localhost", environ={})
    assert (c.port, c.prefix, c.username, c.password) == (1883, "sitl", None, None)
    s = parse_mqtt_url("mqtts://localhost/", vehicle="plane7", environ={})
    assert (s.port, s.tls, s.topic_root) == (8883, True, "sitl/plane7")


def test_ipv6_host():
    c = parse_mqtt_url("mqtt://[::1]:1900/x", environ={})
    assert (c.host, c.port) == ("::1", 1900)
    assert c.redacted_url == "mqtt://[::1]:1900/x"


def test_the_password_can_come_from_the_environment():
    c = parse_mqtt_url("mqtt://sim@h:1", environ={PASSWORD_ENV: "from-env"})
    assert c.password == "from-env"


@pytest.mark.parametrize(
    ("url", "says"),
    [
        ("http://h:1883", "scheme"),
        ("mqtt://:1883", "no host"),
        ("mqtt://h:notaport", "Port"),
        ("mqtt://h:70000", "out of range"),
        ("mqtt://h:1883/sitl?x=1", "query"),
        ("mqtt://h:1883/si+tl", "topic level"),
        ("mqtt://h:1883/a//b", "topic level"),
        ("mqtt://h:1883/#", "fragment"),
    ],
)
def test_bad_urls_are_refused_naming_the_fault(url, says):
    with pytest.raises(ValueError, match=says):
        parse_mqtt_url(url, environ={})


def test_a_bad_vehicle_name_is_refused():
    with pytest.raises(ValueError, match="vehicle"):
        parse_mqtt_url("mqtt://h", vehicle="a/b", environ={})


def test_tls_files_need_mqtts_and_must_exist(tmp_path):
    ca = tmp_path / "ca.pem"
    ca.write_text("x")
    with pytest.raises(ValueError, match="mqtts"):
        parse_mqtt_url("mqtt://h", ca_file=ca, environ={})
    with pytest.raises(ValueError, match="no such file"):
        parse_mqtt_url("mqtts://h", ca_file=tmp_path / "missing.pem", environ={})
    with pytest.raises(ValueError, match="go together"):
        parse_mqtt_url("mqtts://h", ca_file=ca, cert_file=ca, environ={})
    assert parse_mqtt_url("mqtts://h", ca_file=ca, environ={}).ca_file == ca


def test_the_password_never_shows_in_repr_or_errors():
    secret = "hunter2-very-secret"
    c = parse_mqtt_url(f"mqtt://sim:{secret}@h:1883/p", environ={})
    assert secret not in repr(c)
    assert secret not in str(c)
    assert secret not in c.redacted_url
    assert c.redacted_url == "mqtt://sim:***@h:1883/p"
    with pytest.raises(ValueError) as error:
        parse_mqtt_url(f"mqtt://sim:{secret}@h:1883/p?q=1", environ={})
    assert secret not in str(error.value)
    with pytest.raises(ValueError) as error:
        parse_mqtt_url(f"mqtt://sim:{secret}@h:99999/p", environ={})
    assert secret not in str(error.value)


def test_a_password_needs_a_user():
    with pytest.raises(ValueError, match="user"):
        MqttConfig(host="h", password="x")


def test_rates_default_and_override():
    rates = mqtt_telemetry.parse_rates(["position=25", "health=0"])
    assert rates["position"] == 25.0
    assert rates["health"] == 0.0
    assert rates["attitude"] == mqtt_telemetry.DEFAULT_RATES_HZ["attitude"]
    for bad, says in [("position", "KIND=HZ"), ("speed=1", "KIND"), ("position=x", "number")]:
        with pytest.raises(ValueError, match=says):
            mqtt_telemetry.parse_rates([bad])
    with pytest.raises(ValueError, match=r"0\.\.250"):
        mqtt_telemetry.parse_rates(["position=1000"])


def test_commands_parse_to_typed_commands():
    assert parse_command('{"command": "mode", "mode": "loiter"}') == ModeCommand(Mode.LOITER)
    assert parse_command(b'{"command": "rtl", "id": 7}') == ModeCommand(Mode.RTL, 7)
    fail = parse_command('{"command": "fail", "fault": "gps-loss"}')
    assert isinstance(fail, FaultCommand)
    assert fail.fault.name == "gps-loss"
    bias = parse_command('{"command": "fail", "fault": "baro-bias", "value": 50}')
    assert bias.fault.value == (50.0,)
    wind = parse_command('{"command": "wind", "speed_mps": 10, "from_deg": -90}')
    assert wind == WindCommand(10.0, 270.0)


@pytest.mark.parametrize(
    ("raw", "says"),
    [
        ("not json", "not JSON"),
        (b"\xff\xfe", "not JSON"),
        ("[1, 2]", "JSON object"),
        ('{"command": "selfdestruct"}', "unknown command"),
        ('{"mode": "RTL"}', "unknown command None"),
        ('{"command": "mode", "mode": "WARP"}', "unknown mode"),
        ('{"command": "mode"}', "unknown mode None"),
        ('{"command": "fail", "fault": "wings"}', "unknown fault"),
        ('{"command": "fail", "fault": "baro-bias"}', "needs a value"),
        ('{"command": "fail", "fault": "gps-loss", "value": 3}', "takes no value"),
        ('{"command": "fail", "fault": "baro-bias", "value": "x"}', "number"),
        ('{"command": "wind", "speed_mps": -1, "from_deg": 0}', r"outside \[0, 60\] m/s"),
        ('{"command": "wind", "speed_mps": 5}', "from_deg"),
        ('{"command": "wind", "speed_mps": true, "from_deg": 0}', "speed_mps"),
        ('{"command": "rtl", "id": {"a": 1}}', "id"),
        ("x" * 5000, "too long"),
    ],
)
def test_bad_commands_are_refused_with_the_reason(raw, says):
    with pytest.raises(CommandError, match=says):
        parse_command(raw)


def test_a_refused_command_keeps_its_id():
    with pytest.raises(CommandError) as error:
        parse_command('{"command": "mode", "mode": "WARP", "id": "abc"}')
    assert error.value.request_id == "abc"


def test_payloads_are_json_with_units_and_no_nan():
    text = mqtt_telemetry.encode(mqtt_telemetry.velocity(1.0, (3.0, 4.0, -1.0)))
    v = json.loads(text)
    assert v["ground_speed_mps"] == pytest.approx(5.0)
    assert v["course_deg"] == pytest.approx(math.degrees(math.atan2(4.0, 3.0)))
    assert v["climb_mps"] == pytest.approx(1.0)
    a = json.loads(mqtt_telemetry.encode(mqtt_telemetry.attitude(0.0, (1.0, 0, 0, 0), (0, 0, 0))))
    assert (a["roll_deg"], a["pitch_deg"], a["heading_deg"]) == (0.0, 0.0, 0.0)
    m = json.loads(mqtt_telemetry.encode(mqtt_telemetry.mission(0.0, 3, None, 0, False, math.nan)))
    assert m["target_distance_m"] is None


def fly_parser():
    parser = argparse.ArgumentParser()
    add_mqtt_arguments(parser)
    return parser


def test_fly_arguments_without_mqtt_give_no_service_and_refuse_orphans():
    parser = fly_parser()
    assert mqtt_service_from_args(parser.parse_args([])) is None
    with pytest.raises(ValueError, match="--mqtt-rate without --mqtt"):
        mqtt_service_from_args(parser.parse_args(["--mqtt-rate", "position=1"]))
    with pytest.raises(ValueError, match="--mqtt-ca"):
        mqtt_service_from_args(parser.parse_args(["--mqtt-ca", "x.pem"]))


def test_fly_arguments_are_checked_before_connecting(tmp_path):
    parser = fly_parser()
    with pytest.raises(ValueError, match="no such file"):
        mqtt_service_from_args(
            parser.parse_args(["--mqtt", "mqtts://h", "--mqtt-ca", str(tmp_path / "no.pem")])
        )
    with pytest.raises(ValueError, match="KIND"):
        mqtt_service_from_args(parser.parse_args(["--mqtt", "mqtt://h", "--mqtt-rate", "x=1"]))
