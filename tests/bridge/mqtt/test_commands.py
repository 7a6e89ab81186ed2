"""The broker's commands (bridge/mqtt/commands.py): every payload answered, ranges enforced."""

import contextlib
import json

import pytest
from fuzz_settings import FUZZ
from hypothesis import given
from hypothesis import strategies as st

from bridge.mqtt.commands import MAX_COMMAND_BYTES, CommandError, WindCommand, parse_command
from sitl.autopilot.param_table import SIM_SPECS, SIM_WIND_DIR, SIM_WIND_SPD
from sitl.environment.wind import (
    WIND_FROM_MAX_DEG,
    WIND_FROM_MIN_DEG,
    WIND_SPEED_MAX_MPS,
    WIND_SPEED_MIN_MPS,
    parse_wind,
)
from sitl.sim.faults import ScheduledFault


def test_one_wind_range_on_every_path():
    """Issue 13 defect 3: the CLI, faults, MQTT and SIM_WIND_* take the same ranges."""
    specs = {s.name: s for s in SIM_SPECS}
    assert (specs[SIM_WIND_SPD].minimum, specs[SIM_WIND_SPD].maximum) == (
        WIND_SPEED_MIN_MPS,
        WIND_SPEED_MAX_MPS,
    )
    assert (specs[SIM_WIND_DIR].minimum, specs[SIM_WIND_DIR].maximum) == (
        WIND_FROM_MIN_DEG,
        WIND_FROM_MAX_DEG,
    )
    top = WIND_SPEED_MAX_MPS
    assert parse_wind(f"{top}@0").speed_mps == top
    assert ScheduledFault.parse(f"wind={top}/0@1").value == (top, 0.0)
    for speed in (1e308, top + 0.01):
        with pytest.raises(ValueError, match="speed"):
            parse_wind(f"{speed}@0")
        with pytest.raises(ValueError, match="wind speed"):
            ScheduledFault.parse(f"wind={speed}/0@1")
        with pytest.raises(CommandError, match="wind speed"):
            parse_command(f'{{"command": "wind", "speed_mps": {speed}, "from_deg": 0}}')
    with pytest.raises(ValueError, match="wind direction"):
        ScheduledFault.parse("wind=5/400@1")
    with pytest.raises(CommandError, match="wind direction"):
        parse_command('{"command": "wind", "speed_mps": 5, "from_deg": 400}')


# --- issue 13 defect 4: payloads that escaped the parser
BIG_INT = "9" * 400
DEEP = "[" * 2000 + "]" * 2000


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        (f'{{"command": "wind", "speed_mps": {BIG_INT}, "from_deg": 0}}', "float range"),
        (f'{{"command": "rtl", "id": {BIG_INT}}}', "float range"),
        (DEEP, "nested too deeply"),
        ('{"command": "mode", "mode": ' + DEEP + "}", "nested too deeply"),
        ('{"command": "wind", "speed_mps": NaN, "from_deg": 0}', "not a JSON number"),
        ("x" * (MAX_COMMAND_BYTES + 1), "too long"),
        ("é" * (MAX_COMMAND_BYTES // 2 + 1), "too long"),  # bytes, not characters
    ],
)
def test_payloads_that_escaped_the_parser_are_refused_with_the_reason(payload, reason):
    for raw in (payload, payload.encode()):
        with pytest.raises(CommandError, match=reason):
            parse_command(raw)


def test_a_bool_id_is_refused():
    with pytest.raises(CommandError, match="id must be"):
        parse_command('{"command": "rtl", "id": true}')


def test_the_wind_direction_is_kept_within_a_circle():
    command = parse_command('{"command": "wind", "speed_mps": 5, "from_deg": -90}')
    assert isinstance(command, WindCommand)
    assert (command.speed_mps, command.from_deg) == (5.0, 270.0)


# --- "returns a value or raises our documented error, never anything else"
JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats()
    | st.text(max_size=20),
    lambda children: (
        st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10), children, max_size=5)
    ),
    max_leaves=30,
)
COMMAND_KEYS = st.sampled_from(
    ["command", "id", "mode", "fault", "value", "speed_mps", "from_deg", "x"]
)
COMMANDS = st.dictionaries(
    COMMAND_KEYS,
    JSON_VALUES
    | st.sampled_from(["mode", "rtl", "fail", "wind", "AUTO", "gps-loss", "gyro-bias", "engine"]),
    max_size=5,
)


def _check(raw: bytes | str) -> None:
    """parse_command returns a command or raises CommandError, never anything else."""
    with contextlib.suppress(CommandError):
        parse_command(raw)


@FUZZ
@given(COMMANDS)
def test_fuzz_command_objects(data):
    _check(json.dumps(data))


@FUZZ
@given(st.binary(max_size=MAX_COMMAND_BYTES + 8))
def test_fuzz_command_bytes(raw):
    _check(raw)


@FUZZ
@given(st.integers(min_value=1, max_value=3000), st.sampled_from(["[", '{"a":']))
def test_fuzz_nesting(depth, opening):
    closing = "]" if opening == "[" else "}"
    _check(opening * depth + "1" + closing * depth)
