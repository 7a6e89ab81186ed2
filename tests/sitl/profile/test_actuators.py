"""sitl.profile.actuators.ChannelMixer gives controls_from_channels' Controls, bit for bit."""

import math
import random
import struct

import pytest

from sitl.profile.actuators import (
    ActuatorFunction,
    ActuatorMap,
    Channel,
    ChannelMixer,
    NonFiniteControlsError,
    controls_from_channels,
)
from sitl.profile.aircraft import load_aircraft

F = ActuatorFunction
MAPS = [
    ActuatorMap(),  # PX4 airframe 1030
    ActuatorMap((Channel(0, F.ELEVATOR, 0.5, True),)),  # one channel
    ActuatorMap((Channel(1, F.AILERON_RIGHT, 2.0), Channel(3, F.THROTTLE, 0.8))),
    ActuatorMap((Channel(4, F.AILERON_LEFT), Channel(9, F.UNUSED), Channel(15, F.RUDDER))),
    ActuatorMap(()),  # nothing mapped
]


def _bits(controls: object) -> tuple[bytes, ...]:
    """Each control as its 8 bytes (tells -0.0 from 0.0)."""
    return tuple(struct.pack("<d", getattr(controls, k)) for k in vars(controls))


def _float32(values: list[float]) -> tuple[float, ...]:
    """As the link gives them: float32 values from the wire, a tuple of Python floats."""
    return struct.unpack("<16f", struct.pack("<16f", *values))


@pytest.mark.parametrize("actuator_map", MAPS)
def test_same_controls_bit_for_bit(actuator_map):
    mixer = ChannelMixer(actuator_map)
    rng = random.Random(11)
    specials = [0.0, -0.0, 1.0, -1.0, 1.5, -1.5, 1e-40, -1e-40, 3e38]
    for k in range(3000):
        if k % 3 == 0:
            values = [rng.choice(specials) for _ in range(16)]
        else:
            values = [rng.uniform(-2.0, 2.0) for _ in range(16)]
        channels = _float32(values)
        brake = rng.choice([0.0, -0.0, 0.3, 2.0, -1.0])
        expected = controls_from_channels(actuator_map, channels, brake)
        assert _bits(mixer(channels, brake)) == _bits(expected)


def test_the_profiles_map_through_the_mixer():
    actuator_map = load_aircraft("c172").actuators
    mixer = ChannelMixer(actuator_map)
    channels = [0.0] * 16
    channels[2], channels[4], channels[5], channels[6], channels[7] = 0.2, 0.8, -0.3, 0.3, 0.5
    c = mixer(tuple(channels))
    assert (c.aileron, c.elevator, c.rudder, c.throttle, c.brake) == (0.3, 0.5, 0.2, 0.8, 0.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_mapped_channel_is_refused_and_named(bad):
    mixer = ChannelMixer(ActuatorMap())
    for index in (3, 5, 8):  # a flap, an aileron, the reversed flap: all mapped
        channels = [0.0] * 16
        channels[index] = bad
        with pytest.raises(NonFiniteControlsError, match=f"channel {index} "):
            mixer(tuple(channels))
    channels = [0.0] * 16
    channels[9] = bad  # unmapped: not looked at
    assert mixer(tuple(channels)) == controls_from_channels(ActuatorMap(), channels)


def test_values_that_overflow_a_sum_are_still_flown():
    m = ActuatorMap((Channel(0, F.ELEVATOR), Channel(1, F.RUDDER)))
    channels = (1e308, 1e308) + (0.0,) * 14  # finite, but their sum is not
    assert ChannelMixer(m)(channels) == controls_from_channels(m, channels)


def test_lists_and_short_sequences_as_the_function():
    mixer = ChannelMixer(ActuatorMap())
    for channels in ([0.1] * 16, [0.4] * 6, (0.2,) * 7, [], [1, 0, 0, 0, 1, 0, 0, 1]):
        expected = controls_from_channels(ActuatorMap(), channels)
        assert _bits(mixer(channels)) == _bits(expected)


def test_controls_are_clipped_with_the_one_clip():
    # surfaces to [-1, 1], throttle and brake to [0, 1]; a zero keeps its sign and a
    # NaN brake stays NaN (the physics step refuses it) instead of reading as released
    actuator_map = ActuatorMap((Channel(0, F.ELEVATOR), Channel(1, F.THROTTLE, 1.0, True)))
    channels = (3.0, 0.0) + (0.0,) * 14
    for mix in (
        ChannelMixer(actuator_map),
        lambda c, b: controls_from_channels(actuator_map, c, b),
    ):
        c = mix(channels, 2.0)
        assert (c.elevator, c.throttle, c.brake) == (1.0, 0.0, 1.0)
        assert math.copysign(1.0, c.throttle) == -1.0  # reversed: -0.0, as clip keeps it
        assert math.isnan(mix(channels, math.nan).brake)
