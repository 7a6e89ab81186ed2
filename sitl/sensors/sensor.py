"""The ``Sensor`` base: a sensor sampled at its own rate, with latency and faults.

Every sensor of this package (imu, barometer, airspeed, gps, magnetometer) is a
``Sensor`` subclass that reads a ``Truth`` and gives a frozen reading in SI units.
The base owns what they share: the schedule on simulated time (readings at
k / rate_hz), the latency line (``delay``), the faults injected and their combined
effect (``faults``), and the error channels keyed by the sensor's name (``noise``).
"""

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Generic, TypeVar

from sitl.model.truth import Truth
from sitl.sensors.delay import TIME_TOLERANCE_S, DelayLine
from sitl.sensors.faults import BASIC_FAULTS, NO_FAULTS, Fault, FaultEffects, FaultKind
from sitl.sensors.noise import NoiseChannel, NoiseSpec, Seed, stream_seed

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

_floor = math.floor

R = TypeVar("R", bound="DataclassInstance")  # a reading: a dataclass with a time_s field


class Sensor(Generic[R]):
    """A sensor sampled at its own rate on simulated time, with latency and faults.

    Call ``update(truth)`` with every truth snapshot (every physics step, times not
    decreasing): it returns a reading when one is due (at times k / rate_hz, the
    first at the first call) and None otherwise. A reading at time t measures the
    truth of t - latency_s (the oldest truth seen, until there is one so old) and is
    stamped t. Subclasses give ``_measure`` (any faults) and may give a faster
    ``_measure_clean`` (no faults: the same numbers).
    """

    supported_faults: frozenset[FaultKind] = BASIC_FAULTS
    primary_dim: int = 1  # components of the measurement that BIAS faults shift

    def __init__(self, name: str, rate_hz: float, latency_s: float = 0.0) -> None:
        """Sensor ``name`` at ``rate_hz`` [Hz] that reports truth ``latency_s`` [s] old."""
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"{name}: rate_hz must be finite and > 0, got {rate_hz!r}")
        if not (math.isfinite(latency_s) and latency_s >= 0.0):
            raise ValueError(f"{name}: latency_s must be finite and >= 0, got {latency_s!r}")
        self.name = name
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz
        self.latency_s = latency_s
        self._delay: DelayLine[Truth] | None = DelayLine() if latency_s > 0.0 else None
        self._faults: list[Fault] = []
        self._next_due_s = -math.inf
        self._last_time_s = -math.inf
        self._last_output: R | None = None
        self._held: R | None = None

    @property
    def faults(self) -> tuple[Fault, ...]:
        """Faults injected and not yet over."""
        return tuple(self._faults)

    def noise_channel(
        self, spec: NoiseSpec, dim: int, stream: str, seed: Seed, noise_scale: float
    ) -> NoiseChannel:
        """An error channel sampled at this sensor's period.

        Its stream is keyed by (seed, sensor name, stream name): no other sensor shifts it.
        """
        return NoiseChannel(
            spec, dim, self.period_s, stream_seed(seed, self.name, stream), scale=noise_scale
        )

    def inject(self, fault: Fault) -> None:
        """Add a fault (it acts on its own interval of simulated time)."""
        if fault.kind not in self.supported_faults:
            raise ValueError(f"{self.name} does not support {fault.kind.name} faults")
        if fault.kind is FaultKind.BIAS and len(fault.bias) not in (1, self.primary_dim):
            raise ValueError(
                f"{self.name}: a BIAS fault needs 1 or {self.primary_dim} values, "
                f"got {len(fault.bias)}"
            )
        self._faults.append(fault)

    def clear_faults(self, kind: FaultKind | None = None) -> None:
        """Remove every fault, or those of one kind (recovery at the next sample)."""
        if kind is None:
            self._faults.clear()
        else:
            self._faults = [f for f in self._faults if f.kind is not kind]

    def _effects(self, time_s: float) -> FaultEffects:
        """The faults acting at ``time_s``, combined; expired ones are dropped."""
        self._faults = [f for f in self._faults if f.end_s > time_s]
        active = [f for f in self._faults if f.active(time_s)]
        if not active:
            return NO_FAULTS
        scale = 1.0
        bias: list[float] | None = None
        for fault in active:
            if fault.kind is FaultKind.NOISE:
                scale *= fault.noise_scale
            elif fault.kind is FaultKind.BIAS:
                values = fault.bias * self.primary_dim if len(fault.bias) == 1 else fault.bias
                if bias is None:
                    bias = list(values)
                else:
                    bias = [a + b for a, b in zip(bias, values, strict=True)]
        kinds = {f.kind for f in active}
        return FaultEffects(
            stuck=FaultKind.STUCK in kinds,
            dropout=FaultKind.DROPOUT in kinds,
            gps_loss=FaultKind.GPS_LOSS in kinds,
            noise_scale=scale,
            bias=None if bias is None else tuple(bias),
        )

    def idle(self, truth: Truth) -> bool:
        """True when ``update(truth)`` would give no reading and it has done its work.

        That is when no reading is due and time does not go back: the time is noted
        and the truth delayed as ``update`` does.
        """
        t = truth.time_s
        if t < self._next_due_s and t >= self._last_time_s:
            self._last_time_s = t
            if self._delay is not None:
                self._delay.push(t, truth)
            return True
        return False

    def update(self, truth: Truth) -> R | None:
        """The reading due at ``truth.time_s``, or None (not due, or a dropout)."""
        t = truth.time_s
        if t < self._last_time_s:
            raise ValueError(
                f"{self.name}: time went back from {self._last_time_s} s to {t} s; "
                "reset the sensors"
            )
        self._last_time_s = t
        if self._delay is not None:
            self._delay.push(t, truth)
        if t < self._next_due_s:
            return None
        return self._take(truth, t)

    def _take(self, truth: Truth, t: float) -> R | None:
        """The reading due at ``t`` = ``truth.time_s`` [s], or None (a dropout).

        ``update`` without its checks: the caller has refused time going back, delayed
        the truth and found a reading due (``SensorSuite.sample`` does it for all).
        """
        self._last_time_s = t
        self._next_due_s = (
            _floor((t + TIME_TOLERANCE_S) * self.rate_hz) + 1
        ) * self.period_s - TIME_TOLERANCE_S
        delay = self._delay
        source = truth if delay is None else delay.at(t - self.latency_s)
        effects = self._effects(t) if self._faults else NO_FAULTS
        if effects is NO_FAULTS:  # (no faults, or none acting now)
            reading = self._measure_clean(source, t)
            self._held = None
            self._last_output = reading
            return reading
        reading = self._measure(source, t, effects)
        if effects.stuck:
            if self._held is None:
                self._held = reading if self._last_output is None else self._last_output
            reading = self._restamp(self._held, t)
        else:
            self._held = None
        if effects.dropout:
            return None
        self._last_output = reading
        return reading

    def _restamp(self, reading: R, time_s: float) -> R:
        """``reading`` (a dataclass) with the time stamp ``time_s``."""
        return replace(reading, time_s=time_s)

    def _measure(self, truth: Truth, time_s: float, effects: FaultEffects) -> R:
        """The reading stamped ``time_s`` of ``truth`` under ``effects``."""
        raise NotImplementedError

    def _measure_clean(self, truth: Truth, time_s: float) -> R:
        """``_measure(truth, time_s, NO_FAULTS)``; subclasses give a faster one."""
        return self._measure(truth, time_s, NO_FAULTS)
