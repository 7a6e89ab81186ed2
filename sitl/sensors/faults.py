"""Sensor faults: what changes a sensor's output between two simulated times.

A ``Fault`` is one of the ``FaultKind``s on an interval [start_s, end_s) of simulated
time [s]: stuck at the last value, an extra bias, a noise multiplier, a dropout (no
readings), and for a GNSS receiver the loss of its fix. The ``Sensor`` base
(``sitl.sensors.sensor``) combines the faults acting at a sample into
``FaultEffects``. The error processes (``sitl.sensors.noise``) run on under every
fault, so that after a fault the streams are those of a run without it.
"""

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from sitl.sensors.noise import Vector


class FaultKind(Enum):
    """What a fault does to a sensor's readings."""

    STUCK = "stuck"  # repeats the last reading before the fault (new time stamps)
    BIAS = "bias"  # adds a bias to the primary measurement
    NOISE = "noise"  # multiplies the white noise of every measurement
    DROPOUT = "dropout"  # no readings at all
    GPS_LOSS = "gps-loss"  # a GNSS receiver loses its fix (readings go on, no fix)


@dataclass(frozen=True)
class Fault:
    """A fault active on simulated time [start_s, end_s) [s].

    ``bias`` (BIAS) is in the unit of the sensor's primary measurement, one value for
    all components or one per component; ``noise_scale`` (NOISE) multiplies white noise.
    """

    kind: FaultKind
    start_s: float = -math.inf
    end_s: float = math.inf
    bias: Vector = ()
    noise_scale: float = 1.0

    def __post_init__(self) -> None:
        """Check the interval and the fault's parameter."""
        object.__setattr__(self, "kind", FaultKind(self.kind))
        object.__setattr__(self, "bias", tuple(float(b) for b in np.atleast_1d(self.bias)))
        if not self.start_s < self.end_s:
            raise ValueError(f"a fault needs start_s < end_s, got [{self.start_s}, {self.end_s})")
        if self.kind is FaultKind.BIAS and not (
            self.bias and all(math.isfinite(b) for b in self.bias)
        ):
            raise ValueError(f"a BIAS fault needs finite bias values, got {self.bias!r}")
        if not (math.isfinite(self.noise_scale) and self.noise_scale >= 0.0):
            raise ValueError(f"noise_scale must be finite and >= 0, got {self.noise_scale!r}")

    @classmethod
    def stuck(cls, start_s: float = -math.inf, end_s: float = math.inf) -> "Fault":
        """Readings frozen at the last value before start_s."""
        return cls(FaultKind.STUCK, start_s, end_s)

    @classmethod
    def biased(
        cls, bias: float | Vector, start_s: float = -math.inf, end_s: float = math.inf
    ) -> "Fault":
        """An extra bias on the primary measurement [its unit]."""
        return cls(FaultKind.BIAS, start_s, end_s, bias=tuple(np.atleast_1d(bias).tolist()))

    @classmethod
    def noisy(cls, scale: float, start_s: float = -math.inf, end_s: float = math.inf) -> "Fault":
        """White noise multiplied by ``scale``."""
        return cls(FaultKind.NOISE, start_s, end_s, noise_scale=scale)

    @classmethod
    def dropout(cls, start_s: float = -math.inf, end_s: float = math.inf) -> "Fault":
        """No readings."""
        return cls(FaultKind.DROPOUT, start_s, end_s)

    @classmethod
    def gps_loss(cls, start_s: float = -math.inf, end_s: float = math.inf) -> "Fault":
        """A GNSS receiver without fix (fix type 0, no satellites)."""
        return cls(FaultKind.GPS_LOSS, start_s, end_s)

    def active(self, time_s: float) -> bool:
        """Whether the fault acts at ``time_s`` [s]."""
        return self.start_s <= time_s < self.end_s


@dataclass(frozen=True, slots=True)
class FaultEffects:
    """The combined effect of the faults active at one sample."""

    stuck: bool = False
    dropout: bool = False
    gps_loss: bool = False
    noise_scale: float = 1.0  # product of the NOISE faults' scales
    bias: Vector | None = None  # sum of the BIAS faults' biases [primary unit], None: none


NO_FAULTS = FaultEffects()


BASIC_FAULTS = frozenset({FaultKind.STUCK, FaultKind.BIAS, FaultKind.NOISE, FaultKind.DROPOUT})
