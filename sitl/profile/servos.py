"""ArduPilot's servo outputs -> the model's normalised controls (the ``[servos]`` section).

ArduPilot's JSON SITL backend sends one PWM pulse width [us] per servo output
(docs/PROTOCOL.md section 6). A profile's optional ``[servos]`` section says which
output drives which surface, with the pulse widths of its travel and a reversal
flag, the way ArduPilot's own SERVOn_FUNCTION, SERVOn_MIN, _TRIM, _MAX and
_REVERSED parameters do:

    [servos]
    source = "arduplane"
    outputs = [
        { servo = 1, function = "aileron", min = 1100, trim = 1500, max = 1900 },
        { servo = 3, function = "throttle", min = 1000, max = 2000 },
    ]

The default is ArduPlane's (ArduPlane/Parameters.cpp: SERVO1 aileron, SERVO2
elevator, SERVO3 throttle, SERVO4 rudder) with ArduPilot's default travel 1100 ..
1500 .. 1900 us. A surface's value is the inverse of SRV_Channel's pwm_from_angle:
above the trim (pwm - trim) / (max - trim), below it (pwm - trim) / (trim - min),
negated when reversed; the throttle's is the inverse of pwm_from_range, (pwm - min)
/ (max - min), 1 minus that when reversed. ArduPilot's signs are the book's: its
SITL plane (libraries/SITL/SIM_Plane.h: c_l_deltaa, c_m_deltae, c_n_deltar all > 0)
rolls right, pitches nose up and yaws nose right for a pulse above the trim. A
pulse of 0 is "no output" (ArduPilot's SITL reads it as 1500 us for a surface):
neutral, throttle closed. The values then go through the same channel map as PX4's
outputs (sitl.profile.actuators.ChannelMixer: the one clip and aileron mean).
"""

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self

import numpy as np

from sitl.model.state import Controls
from sitl.profile.actuators import ActuatorFunction, ActuatorMap, Channel, ChannelMixer
from sitl.profile.schema import AircraftProfileError, array_section

MAX_SERVOS = 32  # SERVO_32_ENABLE: ArduPilot's 72-byte servo packet
PWM_MIN_US = 1100  # ArduPilot's default SERVOn_MIN, _TRIM, _MAX (SRV_Channel.cpp)
PWM_TRIM_US = 1500
PWM_MAX_US = 1900
NO_OUTPUT_US = 0  # an output ArduPilot does not drive
SURFACES = ("aileron", "elevator", "rudder")
FUNCTIONS = (*SURFACES, "throttle")
_ACTUATOR_FUNCTION = {
    "aileron": ActuatorFunction.AILERON,
    "elevator": ActuatorFunction.ELEVATOR,
    "rudder": ActuatorFunction.RUDDER,
    "throttle": ActuatorFunction.THROTTLE,
}


@dataclass(frozen=True)
class Servo:
    """One servo output: 1-based number, function and travel [us], reversal."""

    servo: int
    function: str
    min_us: int = PWM_MIN_US
    trim_us: int = PWM_TRIM_US
    max_us: int = PWM_MAX_US
    reversed: bool = False

    def value(self, pwm_us: int) -> float:
        """The normalised output of a pulse (surface -1..1, throttle 0..1, unclipped)."""
        if self.function == "throttle":
            if pwm_us == NO_OUTPUT_US:
                return 0.0
            share = (pwm_us - self.min_us) / (self.max_us - self.min_us)
            return 1.0 - share if self.reversed else share
        if pwm_us == NO_OUTPUT_US:
            return 0.0
        offset = pwm_us - self.trim_us
        span = (self.max_us - self.trim_us) if offset >= 0 else (self.trim_us - self.min_us)
        angle = offset / span
        return -angle if self.reversed else angle


def _arduplane() -> tuple[Servo, ...]:
    return tuple(
        Servo(k + 1, name) for k, name in enumerate(("aileron", "elevator", "throttle", "rudder"))
    )


@dataclass(frozen=True)
class ServoMap:
    """The servo outputs of a profile (the optional ``[servos]`` section)."""

    optional: ClassVar[bool] = True

    outputs: tuple[Servo, ...] = field(default_factory=_arduplane)

    @classmethod
    def from_table(
        cls, origin: str, section: str, table: Any, references: set[str], provenance: dict[str, str]
    ) -> Self:
        """Parse ``[servos]``; an empty table gives ArduPlane's default."""
        where = f"{origin}: {section}"
        raw = array_section(where, section, table, "outputs", references, provenance)
        if raw is None:
            return cls()
        value = cls(tuple(_servo(f"{where}.outputs[{k}]", entry) for k, entry in enumerate(raw)))
        value.validate(where)
        return value

    def validate(self, where: str) -> None:
        """Refuse a servo used twice or a function driven by two servos."""
        numbers = [s.servo for s in self.outputs]
        if len(set(numbers)) != len(numbers):
            raise AircraftProfileError(f"{where}.outputs: a servo is used twice")
        functions = [s.function for s in self.outputs]
        if len(set(functions)) != len(functions):
            raise AircraftProfileError(f"{where}.outputs: a function is mapped twice")

    def pack_into(self, a: np.ndarray) -> None:
        """Nothing to pack: the map acts before the physics."""

    def actuator_map(self) -> ActuatorMap:
        """The channel map of the normalised outputs (channel index = servo - 1)."""
        return ActuatorMap(
            tuple(Channel(s.servo - 1, _ACTUATOR_FUNCTION[s.function]) for s in self.outputs)
        )


def _servo(where: str, entry: Any) -> Servo:
    if not isinstance(entry, dict):
        raise AircraftProfileError(f"{where}: expected {{ servo, function[, min, trim, max] }}")
    unknown = set(entry) - {"servo", "function", "min", "trim", "max", "reversed", "note"}
    if unknown:
        raise AircraftProfileError(f"{where}.{sorted(unknown)[0]}: unknown key")
    servo = entry.get("servo")
    if isinstance(servo, bool) or not isinstance(servo, int) or not 1 <= servo <= MAX_SERVOS:
        raise AircraftProfileError(f"{where}.servo: must be an integer in [1, {MAX_SERVOS}]")
    function = entry.get("function")
    if function not in FUNCTIONS:
        raise AircraftProfileError(f"{where}.function: must be one of {', '.join(FUNCTIONS)}")
    travel = {}
    for key, default in (("min", PWM_MIN_US), ("trim", PWM_TRIM_US), ("max", PWM_MAX_US)):
        value = entry.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not 0 < value < 2**16:
            raise AircraftProfileError(f"{where}.{key}: must be a pulse width in us (1..65535)")
        travel[key] = value
    if function == "throttle":
        if not travel["min"] < travel["max"]:
            raise AircraftProfileError(f"{where}: min < max required")
    elif not travel["min"] < travel["trim"] < travel["max"]:
        raise AircraftProfileError(f"{where}: min < trim < max required")
    is_reversed = entry.get("reversed", False)
    if not isinstance(is_reversed, bool):
        raise AircraftProfileError(f"{where}.reversed: must be true or false")
    return Servo(servo, function, travel["min"], travel["trim"], travel["max"], is_reversed)


class ServoMixer:
    """ArduPilot's PWM outputs -> Controls through a profile's ``[servos]`` map.

    Each mapped servo's pulse becomes its normalised value (``Servo.value``) and the
    values go through ``ChannelMixer`` (the clip and the aileron mean of the PX4 map).
    """

    def __init__(self, servo_map: ServoMap) -> None:
        """Precompute the servos' order and the channel mixer of ``servo_map``."""
        self.servo_map = servo_map
        self._servos = tuple(sorted(servo_map.outputs, key=lambda s: s.servo))
        self._width = 1 + max((s.servo - 1 for s in self._servos), default=-1)
        self._mixer = ChannelMixer(servo_map.actuator_map())

    @property
    def needed(self) -> int:
        """How many outputs (from servo 1) the map reads."""
        return self._width

    def values(self, pwm_us: Sequence[int]) -> tuple[float, ...]:
        """The normalised channel values (index servo - 1; unmapped 0) of the pulses."""
        channels = [0.0] * self._width
        for servo in self._servos:
            channels[servo.servo - 1] = servo.value(pwm_us[servo.servo - 1])
        return tuple(channels)

    def __call__(self, pwm_us: Sequence[int], brake: float = 0.0) -> Controls:
        """The Controls of the pulses [us] (ArduPilot's pwm[], servo 1 first).

        Pulses are integers on the wire; a non-finite one (a float from elsewhere)
        raises NonFiniteControlsError (sitl.profile.actuators), as a PX4 output would.
        """
        return self._mixer(self.values(pwm_us), brake)
