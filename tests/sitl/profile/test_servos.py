"""sitl.profile.servos: ArduPilot's pulses -> Controls, reversal, the [servos] section."""

import pytest

from sitl.profile.aircraft import AircraftProfileError, load_aircraft
from sitl.profile.servos import Servo, ServoMap, ServoMixer

PROFILE = load_aircraft("c172")


def pulses(aileron: int = 1500, elevator: int = 1500, throttle: int = 1000, rudder: int = 1500):
    return (aileron, elevator, throttle, rudder) + (0,) * 12


def test_c172_map_is_arduplanes_outputs() -> None:
    by_servo = {s.servo: s for s in PROFILE.servos.outputs}
    assert [by_servo[k].function for k in (1, 2, 3, 4)] == [
        "aileron", "elevator", "throttle", "rudder"
    ]  # fmt: skip
    assert (by_servo[3].min_us, by_servo[3].max_us) == (1000, 2000)
    assert ServoMap().outputs[0] == Servo(1, "aileron", 1100, 1500, 1900)


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({}, (0.0, 0.0, 0.0, 0.0)),
        ({"aileron": 1900}, (1.0, 0.0, 0.0, 0.0)),
        ({"aileron": 1300}, (-0.5, 0.0, 0.0, 0.0)),
        ({"elevator": 1600}, (0.0, 0.25, 0.0, 0.0)),
        ({"rudder": 1100}, (0.0, 0.0, -1.0, 0.0)),
        ({"throttle": 1750}, (0.0, 0.0, 0.0, 0.75)),
        ({"throttle": 2200, "aileron": 2100}, (1.0, 0.0, 0.0, 1.0)),  # clipped
        ({"throttle": 0, "aileron": 0}, (0.0, 0.0, 0.0, 0.0)),  # no output: neutral, closed
    ],
)
def test_pulses_become_controls(kwargs: dict[str, int], expected: tuple[float, ...]) -> None:
    c = ServoMixer(PROFILE.servos)(pulses(**kwargs))
    assert (c.aileron, c.elevator, c.rudder, c.throttle) == pytest.approx(expected)


def test_asymmetric_travel_uses_each_side() -> None:
    servo = Servo(1, "aileron", 1000, 1400, 1900)
    assert servo.value(1900) == 1.0 and servo.value(1000) == -1.0
    assert servo.value(1650) == pytest.approx(0.5)
    assert servo.value(1200) == pytest.approx(-0.5)


def test_reversal_is_honoured() -> None:
    mixer = ServoMixer(
        ServoMap((Servo(1, "aileron", reversed=True), Servo(3, "throttle", 1000, 1500, 2000, True)))
    )
    c = mixer((1700, 0, 1250, 0))
    assert c.aileron == pytest.approx(-0.5)
    assert c.throttle == pytest.approx(0.75)


def _profile_with(servos: str):
    import tomllib
    from pathlib import Path

    from sitl.profile.aircraft import parse_profile

    path = Path(__file__).parents[3] / "sitl/profile/data/c172.toml"
    document = tomllib.loads(path.read_text().split("\n[servos]")[0] + "\n" + servos)
    return parse_profile("test", document)


def test_section_is_validated() -> None:
    ok = _profile_with(
        '[servos]\noutputs = [{ servo = 5, function = "rudder", reversed = true }]\n'
    )
    assert ok.servos.outputs == (Servo(5, "rudder", reversed=True),)
    for bad, message in [
        ('outputs = [{ servo = 0, function = "rudder" }]', "servo"),
        ('outputs = [{ servo = 1, function = "flap" }]', "function"),
        (
            'outputs = [{ servo = 1, function = "rudder" }, { servo = 1, function = "elevator" }]',
            "twice",
        ),
        ('outputs = [{ servo = 1, function = "rudder", min = 1600 }]', "min < trim"),
        ('outputs = [{ servo = 1, function = "rudder", reversed = 1 }]', "reversed"),
        ('outputs = [{ servo = 1, function = "rudder", speed = 1 }]', "unknown"),
    ]:
        with pytest.raises(AircraftProfileError, match=message):
            _profile_with("[servos]\n" + bad + "\n")
