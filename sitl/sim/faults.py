"""Failure injection: what fails, when, and by how much.

A fault is written ``NAME[=VALUE]@T`` (command line ``--fail``, later MAVLink
parameters), T in seconds of simulated time:

| name                | value            | effect                                          |
|---------------------|------------------|-------------------------------------------------|
| gps-loss            | -                | the GPS loses its fix (no fix, 0 satellites)    |
| gps-restore         | -                | the GPS fix returns                             |
| engine              | -                | the engine stops making power                   |
| engine-restore      | -                | the engine runs again                           |
| wind                | SPEED/FROM_DEG   | the steady wind changes (m/s, deg true from;    |
|                     |                  | ranges: sitl.environment.wind.check_wind)       |
| SENSOR-stuck        | -                | the sensor repeats its last reading             |
| SENSOR-bias         | bias (SI units)  | a bias added to every axis of the reading       |
| SENSOR-noise        | factor           | the sensor's noise multiplied by the factor     |
| SENSOR-restore      | -                | the sensor is healthy again                     |

SENSOR is one of accel, gyro, mag, baro, airspeed, gps.
"""

import math
from dataclasses import dataclass

from sitl.environment.wind import check_wind

SENSORS = ("accel", "gyro", "mag", "baro", "airspeed", "gps")
SENSOR_FAULTS = ("stuck", "bias", "noise", "restore")
PLAIN_FAULTS = ("gps-loss", "gps-restore", "engine", "engine-restore")
NEEDS_VALUE = {"wind", *(f"{s}-bias" for s in SENSORS), *(f"{s}-noise" for s in SENSORS)}
KNOWN = {*PLAIN_FAULTS, "wind", *(f"{s}-{f}" for s in SENSORS for f in SENSOR_FAULTS)}


@dataclass(frozen=True)
class ScheduledFault:
    """One scheduled fault: its name, its value (if any) and its time [s]."""

    name: str
    time_s: float
    value: tuple[float, ...] = ()

    @classmethod
    def parse(cls, text: str) -> "ScheduledFault":
        """Parse ``NAME[=VALUE]@T``; ValueError with the reason otherwise."""
        head, at, time_text = text.rpartition("@")
        if not at:
            raise ValueError(f"fault {text!r}: expected NAME[=VALUE]@T")
        name, eq, value_text = head.partition("=")
        if name not in KNOWN:
            raise ValueError(
                f"fault {text!r}: unknown {name!r} (known: {', '.join(sorted(KNOWN))})"
            )
        try:
            time_s = float(time_text)
            value = tuple(float(v) for v in value_text.split("/")) if eq else ()
        except ValueError:
            raise ValueError(f"fault {text!r}: T and VALUE must be numbers") from None
        if not (math.isfinite(time_s) and time_s >= 0.0) or not all(map(math.isfinite, value)):
            raise ValueError(f"fault {text!r}: T must be >= 0 and VALUE finite")
        if (name in NEEDS_VALUE) != bool(value):
            need = "needs a value" if name in NEEDS_VALUE else "takes no value"
            raise ValueError(f"fault {text!r}: {name} {need}")
        if name == "wind":
            if len(value) != 2:
                raise ValueError(f"fault {text!r}: wind takes SPEED/FROM_DEG")
            try:
                check_wind(*value)
            except ValueError as error:
                raise ValueError(f"fault {text!r}: {error}") from None
        if name != "wind" and len(value) > 1:
            raise ValueError(f"fault {text!r}: {name} takes one value")
        if name.endswith("-noise") and value[0] < 0.0:
            raise ValueError(f"fault {text!r}: a noise factor must be >= 0")
        return cls(name, time_s, value)


class FaultSchedule:
    """Faults in time order; ``due(t)`` hands out those whose time has come, once each."""

    def __init__(self, faults: list[ScheduledFault] | tuple[ScheduledFault, ...] = ()) -> None:
        """Sort the faults by time (stable: same-time faults keep their order)."""
        self._pending = sorted(faults, key=lambda f: f.time_s)

    def due(self, time_s: float) -> list[ScheduledFault]:
        """The faults with time <= ``time_s`` [s] not handed out before."""
        ready = [f for f in self._pending if f.time_s <= time_s + 1e-9]
        self._pending = self._pending[len(ready) :]
        return ready

    @property
    def pending(self) -> tuple[ScheduledFault, ...]:
        """Faults still to come."""
        return tuple(self._pending)
