"""The actuator channel map: autopilot output channels -> the model's normalised controls.

A profile's optional ``[actuators]`` section says which output channel (0-based, the
index into HIL_ACTUATOR_CONTROLS.controls) drives which surface, with a scale and a
reversal flag:

    [actuators]
    channels = [
        { index = 5, function = "aileron_left", reversed = true },
        { index = 6, function = "aileron_right" },
        { index = 7, function = "elevator", scale = 1.0 },
    ]

The default is PX4 airframe 1030 ("Plane SITL"), ROMFS/px4fmu_common/init.d-posix/
airframes/1030_gazebo-classic_plane: PWM_MAIN_FUNC3 204 (rudder), 4 205 (left flap),
5 101 (motor), 6 201 (left aileron, CA_SV_CS0_TRQ_R -0.5), 7 202 (right aileron,
CA_SV_CS1_TRQ_R +0.5), 8 203 (elevator, CA_SV_CS2_TRQ_P +1), 9 206 (right flap,
PWM_MAIN_REV 256). PX4 allocates a positive roll command (right wing down) as a
negative left and a positive right aileron output, a positive pitch command (nose up)
as a positive elevator output, a positive yaw command (nose right) as a positive
rudder output. The book's controls are + rolls right, + nose up, + nose right, so
only the left aileron is reversed; the book's single aileron is the mean of the two.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from operator import itemgetter
from typing import Any, ClassVar, Self

import numpy as np

from sitl.limits import clip_python as clip
from sitl.model.state import Controls
from sitl.profile.schema import AircraftProfileError, array_section

N_CHANNELS = 16  # HIL_ACTUATOR_CONTROLS.controls


class ActuatorFunction(StrEnum):
    """What an output channel drives."""

    AILERON_LEFT = "aileron_left"
    AILERON_RIGHT = "aileron_right"
    AILERON = "aileron"  # one output for both ailerons (ArduPilot's SERVOn_FUNCTION 4)
    ELEVATOR = "elevator"
    RUDDER = "rudder"
    THROTTLE = "throttle"
    FLAP_LEFT = "flap_left"
    FLAP_RIGHT = "flap_right"
    UNUSED = "unused"


@dataclass(frozen=True)
class Channel:
    """One output channel: its 0-based index, function, scale [-] and reversal."""

    index: int
    function: ActuatorFunction
    scale: float = 1.0
    reversed: bool = False

    @property
    def gain(self) -> float:
        """Signed factor from the channel value to the control [-]."""
        return -self.scale if self.reversed else self.scale


def _px4_1030() -> tuple[Channel, ...]:
    f = ActuatorFunction
    return (
        Channel(2, f.RUDDER),
        Channel(3, f.FLAP_LEFT),
        Channel(4, f.THROTTLE),
        Channel(5, f.AILERON_LEFT, reversed=True),
        Channel(6, f.AILERON_RIGHT),
        Channel(7, f.ELEVATOR),
        Channel(8, f.FLAP_RIGHT, reversed=True),
    )


# the outputs whose mean is the book's one aileron (a map has AILERON or the pair)
AILERONS = (ActuatorFunction.AILERON, ActuatorFunction.AILERON_LEFT, ActuatorFunction.AILERON_RIGHT)


class NonFiniteControlsError(ValueError):
    """An autopilot sent NaN or infinity on a mapped channel: refused, never integrated."""


@dataclass(frozen=True)
class ActuatorMap:
    """The channel map of a profile (the optional ``[actuators]`` section)."""

    optional: ClassVar[bool] = True

    channels: tuple[Channel, ...] = field(default_factory=_px4_1030)

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse ``[actuators]``; an empty table gives the PX4 1030 default."""
        where = f"{origin}: {section}"
        raw = array_section(where, section, table, "channels", references, provenance)
        if raw is None:
            return cls()
        channels = []
        for k, entry in enumerate(raw):
            channels.append(_channel(f"{where}.channels[{k}]", entry))
        value = cls(tuple(channels))
        value.validate(where)
        return value

    def validate(self, where: str) -> None:
        """Refuse a channel used twice or a surface driven by two channels."""
        indices = [c.index for c in self.channels]
        if len(set(indices)) != len(indices):
            raise AircraftProfileError(f"{where}.channels: a channel index is used twice")
        used = [c.function for c in self.channels if c.function != ActuatorFunction.UNUSED]
        if len(set(used)) != len(used):
            raise AircraftProfileError(f"{where}.channels: a function is mapped twice")
        f = ActuatorFunction
        if f.AILERON in used and (f.AILERON_LEFT in used or f.AILERON_RIGHT in used):
            raise AircraftProfileError(f"{where}.channels: aileron with aileron_left/right")

    def pack_into(self, a: np.ndarray) -> None:
        """Nothing to pack: the map acts before the physics."""

    def rows(self) -> list[tuple[str, float]]:
        """(channel.function, signed gain) pairs for display."""
        return [(f"{c.index}.{c.function}", c.gain) for c in self.channels]


def _channel(where: str, entry: Any) -> Channel:
    if not isinstance(entry, dict):
        raise AircraftProfileError(f"{where}: expected {{ index, function[, scale, reversed] }}")
    unknown = set(entry) - {"index", "function", "scale", "reversed", "note"}
    if unknown:
        raise AircraftProfileError(f"{where}.{sorted(unknown)[0]}: unknown key")
    index = entry.get("index")
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < N_CHANNELS:
        raise AircraftProfileError(f"{where}.index: must be an integer in [0, {N_CHANNELS})")
    try:
        function = ActuatorFunction(entry.get("function", ""))
    except ValueError:
        names = ", ".join(f.value for f in ActuatorFunction)
        raise AircraftProfileError(f"{where}.function: must be one of {names}") from None
    scale = entry.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not math.isfinite(scale):
        raise AircraftProfileError(f"{where}.scale: must be a finite number")
    is_reversed = entry.get("reversed", False)
    if not isinstance(is_reversed, bool):
        raise AircraftProfileError(f"{where}.reversed: must be true or false")
    return Channel(index, function, float(scale), is_reversed)


def controls_from_channels(
    actuator_map: ActuatorMap, channels: Sequence[float], brake: float = 0.0
) -> Controls:
    """The book's Controls from 16 autopilot outputs (servos -1..1, motor 0..1).

    Ailerons: the mean of the mapped left and right channels, each with its sign.
    Every control is clipped to its range. A NaN or infinite value on a mapped
    channel raises NonFiniteControlsError (the caller keeps its previous controls).
    ``ChannelMixer(actuator_map)`` gives the same Controls, faster, for a map used
    every step.
    """
    values: dict[ActuatorFunction, float] = {}
    for channel in actuator_map.channels:
        if channel.function == ActuatorFunction.UNUSED or channel.index >= len(channels):
            continue
        raw = float(channels[channel.index])
        if not math.isfinite(raw):
            raise NonFiniteControlsError(
                f"channel {channel.index} ({channel.function}) is {raw}: controls refused"
            )
        values[channel.function] = raw * channel.gain
    f = ActuatorFunction
    ailerons = [values[k] for k in AILERONS if k in values]
    aileron = sum(ailerons) / len(ailerons) if ailerons else 0.0
    return Controls(
        aileron=clip(aileron, -1.0, 1.0),
        elevator=clip(values.get(f.ELEVATOR, 0.0), -1.0, 1.0),
        rudder=clip(values.get(f.RUDDER, 0.0), -1.0, 1.0),
        throttle=clip(values.get(f.THROTTLE, 0.0), 0.0, 1.0),
        brake=clip(brake, 0.0, 1.0),
    )


_NONE = -1  # a control no channel drives


class ChannelMixer:
    """``controls_from_channels`` of one map, with the map's work done once.

    The mapped channels' indices and signed gains are read from the map when the
    mixer is built; a call picks the mapped values with one ``itemgetter``, checks
    them all finite with one sum and computes each control with its gain and clip:
    the same Controls, bit for bit, as ``controls_from_channels`` (which it falls
    back on for anything but a tuple of all the mapped channels, and to name a
    non-finite channel).
    """

    def __init__(self, actuator_map: ActuatorMap) -> None:
        """Precompute the channel index and signed gain of each control of ``actuator_map``."""
        self.actuator_map = actuator_map
        f = ActuatorFunction
        mapped = [c for c in actuator_map.channels if c.function != f.UNUSED]
        self._needed = 1 + max((c.index for c in mapped), default=-1)
        indices = tuple(c.index for c in mapped)
        getter = itemgetter(*indices) if indices else (lambda channels: ())
        self._pick = getter if len(indices) != 1 else (lambda channels: (channels[indices[0]],))
        position = {c.function: k for k, c in enumerate(mapped)}
        gain = {c.function: float(c.gain) for c in mapped}

        def slot(function: ActuatorFunction) -> tuple[int, float]:
            return position.get(function, _NONE), gain.get(function, 0.0)

        self._ailerons = tuple(slot(k) for k in AILERONS if k in position)
        (self._elevator, self._elevator_gain) = slot(f.ELEVATOR)
        (self._rudder, self._rudder_gain) = slot(f.RUDDER)
        (self._throttle, self._throttle_gain) = slot(f.THROTTLE)

    def __call__(self, channels: Sequence[float], brake: float = 0.0) -> Controls:
        """The Controls of ``channels`` (16 outputs); NonFiniteControlsError as the function."""
        if type(channels) is not tuple or len(channels) < self._needed:
            return controls_from_channels(self.actuator_map, channels, brake)
        got = self._pick(channels)
        if not math.isfinite(sum(got)):  # a NaN or infinity somewhere (or an overflow)
            return controls_from_channels(self.actuator_map, channels, brake)
        ailerons = self._ailerons
        if len(ailerons) == 2:
            (left, left_gain), (right, right_gain) = ailerons
            # (sum() of a list starts from int 0: 0 + x keeps the sign of a zero as here)
            aileron = (0 + got[left] * left_gain + got[right] * right_gain) / 2
        elif ailerons:
            ((one, one_gain),) = ailerons
            aileron = (0 + got[one] * one_gain) / 1
        else:
            aileron = 0.0
        k = self._elevator
        elevator = got[k] * self._elevator_gain if k != _NONE else 0.0
        k = self._rudder
        rudder = got[k] * self._rudder_gain if k != _NONE else 0.0
        k = self._throttle
        throttle = got[k] * self._throttle_gain if k != _NONE else 0.0
        return Controls(
            clip(aileron, -1.0, 1.0),
            clip(elevator, -1.0, 1.0),
            clip(rudder, -1.0, 1.0),
            clip(throttle, 0.0, 1.0),
            clip(brake, 0.0, 1.0),
        )


def channels_from_controls(actuator_map: ActuatorMap, controls: Controls) -> list[float]:
    """16 autopilot outputs from the book's Controls: the inverse of controls_from_channels.

    Each mapped channel carries its control divided by the channel's signed gain (both
    ailerons the one aileron, each with its sign; flaps and unused channels 0), clipped
    to the outputs' range [-1, 1] (servos; the motor's 0..1 stays within it). The
    brake has no channel in the map and is not sent. ``controls_from_channels`` of
    the result gives ``controls`` back (brake 0) whenever no channel was clipped.
    """
    f = ActuatorFunction
    wanted = {
        f.AILERON: controls.aileron,
        f.AILERON_LEFT: controls.aileron,
        f.AILERON_RIGHT: controls.aileron,
        f.ELEVATOR: controls.elevator,
        f.RUDDER: controls.rudder,
        f.THROTTLE: controls.throttle,
    }
    channels = [0.0] * N_CHANNELS
    for channel in actuator_map.channels:
        value = wanted.get(channel.function)
        if value is None or channel.gain == 0.0:
            continue
        channels[channel.index] = clip(value / channel.gain, -1.0, 1.0)
    return channels
