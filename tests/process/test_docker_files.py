"""docker/ stays honest without a Docker engine: the compose file parses, every command
given to the simulator image is a valid ``sitl`` invocation (the commented PX4 services
too), the Dockerfile copies what exists and runs ``sitl`` as a non-root user, and the
broker's config and ACL load in a real mosquitto and guard the command topic."""

import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest
import yaml
from mosquitto import Broker, Listener, wait_for

from bridge.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]
DOCKER = ROOT / "docker"
COMPOSE = DOCKER / "compose.yaml"
DOCKERFILE = DOCKER / "Dockerfile"
PX4_BLOCK = re.compile(r"^  # --- PX4.*?$(.*?)^  # --- end PX4", re.M | re.S)


def compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())


def commented_services() -> dict:
    """The commented PX4 services as YAML (lines with one #; ## lines are prose)."""
    block = PX4_BLOCK.search(COMPOSE.read_text())
    assert block, "the commented PX4 block is marked '# --- PX4' ... '# --- end PX4'"
    lines = [
        line.replace("# ", "", 1) if line.strip() != "#" else ""
        for line in block.group(1).splitlines()
        if line.strip() and not line.strip().startswith("##")
    ]
    return yaml.safe_load("\n".join(line[2:] for line in lines))


def runs_sitl(service: dict) -> bool:
    """Whether the service runs the simulator image (entrypoint sitl)."""
    build = service.get("build") or {}
    return service.get("image") == "sitl-bridge:local" or (
        isinstance(build, dict) and build.get("dockerfile") == "docker/Dockerfile"
    )


def sitl_arguments(service: dict) -> list[str]:
    command = service["command"]
    args = shlex.split(command) if isinstance(command, str) else [str(a) for a in command]
    return args[1:] if args and args[0] == "sitl" else args


def parse_sitl(args: list[str]):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            return build_parser().parse_args(args)
    except SystemExit:
        pytest.fail(f"`sitl {shlex.join(args)}` does not parse: {err.getvalue().strip()}")


def test_compose_has_the_simulator_mosquitto_and_a_commented_px4():
    services = compose()["services"]
    assert {"sitl", "mosquitto"} <= services.keys()
    assert services["mosquitto"]["image"].startswith("eclipse-mosquitto:2")
    assert "127.0.0.1:1883:1883" in services["mosquitto"]["ports"]
    px4 = commented_services()
    assert {"sitl-px4", "px4"} <= px4.keys()
    assert px4["px4"]["environment"]["PX4_SYS_AUTOSTART"] == "1030"


def test_every_simulator_command_is_a_valid_sitl_invocation():
    services = {**compose()["services"], **commented_services()}
    checked = []
    for name, service in services.items():
        if not runs_sitl(service):
            continue
        args = parse_sitl(sitl_arguments(service))
        assert args.command == "fly", name
        checked.append(name)
    assert sorted(checked) == ["sitl", "sitl-px4"]


def test_the_simulator_flies_the_book_scenario_with_mqtt_to_the_broker():
    service = compose()["services"]["sitl"]
    args = parse_sitl(sitl_arguments(service))
    assert args.autopilot == "builtin"
    assert (ROOT / args.mission).is_file(), args.mission  # relative to the image's workdir
    assert args.mqtt == "mqtt://sitl@mosquitto:1883/sitl"  # no password in the file
    assert args.bind == "0.0.0.0"
    assert "SITL_MQTT_PASSWORD" in service["environment"]
    from bridge.mqtt.url import parse_mqtt_url

    config = parse_mqtt_url(args.mqtt, environ={"SITL_MQTT_PASSWORD": "x"})
    assert (config.host, config.port, config.username, config.prefix) == (
        "mosquitto",
        1883,
        "sitl",
        "sitl",
    )
    px4 = parse_sitl(sitl_arguments(commented_services()["sitl-px4"]))
    assert (px4.autopilot, px4.port, px4.bind) == ("px4", 4560, "0.0.0.0")


def test_the_dockerfile_is_slim_non_root_installs_the_repository_and_runs_sitl():
    text = DOCKERFILE.read_text()
    instructions = [line for line in text.splitlines() if line and not line.startswith("#")]
    assert instructions[0] == "FROM python:3.11-slim"
    users = [line.split()[1] for line in instructions if line.startswith("USER ")]
    assert users and users[-1] not in ("root", "0")
    assert 'ENTRYPOINT ["sitl"]' in instructions
    assert any(re.search(r"\bpip install \.( |$)", line) for line in instructions)
    for line in instructions:
        if line.startswith("COPY "):
            *sources, _ = line.split()[1:]
            for source in sources:
                assert (ROOT / source).exists(), f"COPY {source}: not in the repository"
    ignore = (DOCKER / "Dockerfile.dockerignore").read_text()
    assert ignore.splitlines()[1] == "*"  # nothing (no .venv, no .git) unless listed


def test_the_brokers_config_loads_and_its_acl_guards_the_command_topic(tmp_path):
    broker = Broker(
        tmp_path,
        users={"sitl": "sitl-pw", "operator": "op-pw"},
        acl=(DOCKER / "mosquitto" / "acl").read_text(),
    )
    # the shipped config, pointed at the test's files and port
    config = (DOCKER / "mosquitto" / "mosquitto.conf").read_text()
    config = (
        config.replace("listener 1883", f"listener {broker.port} 127.0.0.1")
        .replace("/mosquitto/auth/passwd", str(tmp_path / "passwd"))
        .replace("/mosquitto/config/acl", str(tmp_path / "acl"))
        .replace("/mosquitto/data/", f"{tmp_path}/")
        .replace("log_dest stdout", f"log_dest file {broker.log_path}")
    )
    config += "log_type all\n"  # the denials are debug messages
    if "user root" in broker.config_path.read_text():
        config += "user root\n"
    broker.config_path.write_text(config)
    with broker:
        simulator = Listener(broker, ["sitl/+/command"], user="sitl", password="sitl-pw")
        anyone = Listener(broker, ["sitl/#"])
        operator = Listener(broker, ["sitl/#"], user="operator", password="op-pw")
        for client in (simulator, anyone, operator):
            client.wait_subscribed()
        simulator.publish("sitl/vehicle1/position", {"t_s": 1.0})
        anyone.publish("sitl/vehicle1/command", {"command": "fail", "fault": "engine"})
        operator.publish("sitl/vehicle1/command", {"command": "rtl"})
        wait_for(lambda: anyone.heard("/position"), 10, "telemetry read anonymously")
        heard = wait_for(lambda: simulator.heard("/command"), 10, "the operator's command")
        wait_for(lambda: "Denied PUBLISH" in broker.log(), 10, "the anonymous denial")
        for client in (simulator, anyone, operator):
            client.close()
    assert [m.payload for m in heard] == [{"command": "rtl"}]
