"""Sensor configuration files from outside: a configuration or one ValueError.

Issue 13 defect 11 (a rate_hz that is a string, a deeply nested file, seeds "a", -1
and 1e400) and a hypothesis property over mutated configurations (settings:
tests/support/fuzz_settings.py).
"""

import contextlib
import dataclasses
import json

import pytest
from fuzz_settings import FUZZ
from hypothesis import given
from hypothesis import strategies as st

from sitl.sensors import SensorSuite, SensorSuiteConfig, load_sensor_config
from sitl.sensors.suite import SENSOR_CONFIG_TYPES

DEEP = '{"gps": ' * 2000 + "{}" + "}" * 2000


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ('{"gps": {"rate_hz": "fast"}}', r"\[gps.rate_hz\] expected a number"),
        ('{"gps": {"satellites_visible": 9.5}}', "expected an integer"),
        ('{"accelerometer": {"bias_mps2": [1, 2]}}', "expected 3 numbers"),
        ('{"magnetometer": {"date": "soon"}}', "ISO date"),
        (DEEP, "nested too deeply"),
        ('{"seed": "a"}', "seed must be an integer >= 0"),
        ('{"seed": -1}', "seed must be an integer >= 0"),
        ('{"seed": 1e400}', "seed must be an integer >= 0"),
        ('{"seed": true}', "seed must be an integer >= 0"),
        ('{"noise_scale": "x"}', "noise_scale"),
        ("[1, 2]", "a table"),
    ],
)
def test_bad_configurations_give_one_error(tmp_path, text, reason):
    path = tmp_path / "sensors.json"
    path.write_text(text)
    with pytest.raises(ValueError, match=reason):
        load_sensor_config(path)


def test_a_deep_toml_gives_one_error(tmp_path):
    path = tmp_path / "sensors.toml"
    path.write_text("x = " + "[" * 2000 + "]" * 2000 + "\n")
    with pytest.raises(ValueError, match=r"sensors\.toml"):
        load_sensor_config(path)


def test_the_sensor_config_needs_sensors(tmp_path):
    """``sitl simulate --sensor-config`` without ``--sensors`` was silently ignored."""
    from bridge.cli.main import main

    path = tmp_path / "sensors.json"
    path.write_text("{}")
    argv = ["simulate", "--aircraft", "c172", "--duration", "0.1", "--sensor-config", str(path)]
    assert main(argv) == 2


SETTINGS = [
    (section, f.name, f.default)
    for section, config in SENSOR_CONFIG_TYPES.items()
    for f in dataclasses.fields(config)
]
VALUES = (
    st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats()
    | st.none()
    | st.booleans()
    | st.text(max_size=12)
    | st.lists(st.floats(), max_size=4)
)


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(SETTINGS), VALUES), max_size=4), VALUES, VALUES)
def test_fuzz_sensor_configurations(changes, seed, scale):
    data: dict = {"seed": seed, "noise_scale": scale}
    for (section, key, _), value in changes:
        data.setdefault(section, {})[key] = value
    try:
        config = SensorSuiteConfig.from_mapping(json.loads(json.dumps(data)))
    except ValueError:
        return
    with contextlib.suppress(ValueError):
        SensorSuite(config)  # the sensors' own checks: ValueError, never a TypeError
