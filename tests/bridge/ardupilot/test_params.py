"""missions/ardupilot/<profile>.parm: ArduPilot's NAME VALUE format, matching the profile."""

import pytest

from bridge.ardupilot.parm import params_file, read_parm
from sitl.profile.aircraft import load_aircraft

FUNCTION = {"aileron": 4, "elevator": 19, "throttle": 70, "rudder": 21}  # SERVOn_FUNCTION
# what the file must set for ArduPlane SITL to fly the profile with nothing else
REQUIRED = (
    "ARSPD_TYPE", "ARSPD_USE", "AIRSPEED_CRUISE", "AIRSPEED_MIN", "AIRSPEED_MAX",
    "TRIM_THROTTLE", "TECS_CLMB_MAX", "TECS_SINK_MAX", "RLL_RATE_FF", "PTCH_RATE_FF",
    "TKOFF_ROTATE_SPD", "WP_RADIUS", "ROLL_LIMIT_DEG",
)  # fmt: skip


@pytest.mark.parametrize("profile", ["c172", "book-c172"])
def test_parm_file_matches_the_profiles_servo_map(profile: str) -> None:
    values = read_parm(params_file(profile))
    for name in REQUIRED:
        assert name in values, name
    for servo in load_aircraft(profile).servos.outputs:
        key = f"SERVO{servo.servo}_"
        assert values[key + "FUNCTION"] == FUNCTION[servo.function]
        assert values[key + "MIN"] == servo.min_us
        assert values[key + "MAX"] == servo.max_us
        assert values[key + "REVERSED"] == float(servo.reversed)
        if servo.function != "throttle":
            assert values[key + "TRIM"] == servo.trim_us
    assert values["AIRSPEED_MIN"] < values["AIRSPEED_CRUISE"] < values["AIRSPEED_MAX"]


def test_a_profile_without_a_parm_file_is_named() -> None:
    with pytest.raises(ValueError, match="no ArduPlane parameters for 'nope'"):
        params_file("nope")
