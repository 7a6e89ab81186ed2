"""All sensors of one aircraft, with one seed and one configuration.

``SensorSuite.sample(truth)`` is called with every truth snapshot (every physics
step) and returns the readings due at ``truth.time_s``, in a fixed order
(accelerometer, gyroscope, magnetometer, barometer, airspeed, gps). Each sensor's
error streams are keyed by (seed, sensor name), so disabling one sensor or adding
another leaves the others' readings unchanged. Faults go to one sensor, by name or
short name (accel, gyro, mag, baro): ``suite.inject("gps", Fault.gps_loss(60.0, 90.0))``,
``suite.gps.inject(...)``; an open-ended fault ends with
``suite.clear_faults("gps", FaultKind.GPS_LOSS)`` (or all of a sensor's faults).

A configuration is a frozen dataclass, or a TOML/JSON file of the same shape::

    seed = 42
    noise_scale = 1.0          # multiplies every deviation (0: exact sensors)
    [gps]
    rate_hz = 5.0
    latency_s = 0.2
    [airspeed]
    enabled = false            # no such sensor
"""

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np

from sitl import json_input
from sitl.model.truth import Truth
from sitl.sensors.airspeed import AirspeedConfig, AirspeedReading, AirspeedSensor
from sitl.sensors.barometer import Barometer, BarometerConfig, BaroReading
from sitl.sensors.faults import Fault, FaultKind
from sitl.sensors.gps import Gps, GpsConfig, GpsReading
from sitl.sensors.imu import (
    Accelerometer,
    AccelerometerConfig,
    AccelReading,
    GyroReading,
    Gyroscope,
    GyroscopeConfig,
)
from sitl.sensors.magnetometer import FieldModel, Magnetometer, MagnetometerConfig, MagReading
from sitl.sensors.noise import Seed
from sitl.sensors.sensor import Sensor

Reading = AccelReading | GyroReading | MagReading | BaroReading | AirspeedReading | GpsReading

# The sensors by name (the keys of the suite, of the configuration and of the seeds),
# with the type of their configuration.
SENSOR_CONFIG_TYPES: dict[str, type] = {
    "accelerometer": AccelerometerConfig,
    "gyroscope": GyroscopeConfig,
    "magnetometer": MagnetometerConfig,
    "barometer": BarometerConfig,
    "airspeed": AirspeedConfig,
    "gps": GpsConfig,
}
SENSOR_NAMES = tuple(SENSOR_CONFIG_TYPES)
# Short names, as the failure injection writes them (sitl/sim/faults.py: accel, gyro, ...).
SENSOR_ALIASES = {
    "accel": "accelerometer",
    "gyro": "gyroscope",
    "mag": "magnetometer",
    "baro": "barometer",
}


@dataclass(frozen=True)
class SensorSuiteConfig:
    """Seed, global noise scale and one configuration per sensor (None: no such sensor)."""

    seed: Seed = 0
    noise_scale: float = 1.0
    accelerometer: AccelerometerConfig | None = field(default_factory=AccelerometerConfig)
    gyroscope: GyroscopeConfig | None = field(default_factory=GyroscopeConfig)
    magnetometer: MagnetometerConfig | None = field(default_factory=MagnetometerConfig)
    barometer: BarometerConfig | None = field(default_factory=BarometerConfig)
    airspeed: AirspeedConfig | None = field(default_factory=AirspeedConfig)
    gps: GpsConfig | None = field(default_factory=GpsConfig)

    def __post_init__(self) -> None:
        """Refuse a seed that is not an integer >= 0 and a negative noise scale."""
        seed = self.seed
        if not isinstance(seed, np.random.SeedSequence) and not (
            isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0
        ):
            raise ValueError(f"seed must be an integer >= 0, got {json_input.shown(seed)}")
        if not (_is_number(self.noise_scale) and self.noise_scale >= 0.0):
            raise ValueError(f"noise_scale must be >= 0, got {self.noise_scale!r}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "SensorSuiteConfig":
        """A configuration from nested mappings (a parsed TOML or JSON file).

        Unknown keys are errors; a sensor section ``enabled = false`` removes the
        sensor; lists become tuples and ISO date strings dates.
        """
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown sensor configuration keys: {sorted(unknown)}")
        values: dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in data:
                continue
            value = data[f.name]
            if f.name in SENSOR_CONFIG_TYPES:
                values[f.name] = _section(SENSOR_CONFIG_TYPES[f.name], value, f.name)
            else:
                values[f.name] = value
        return cls(**values)


def _section(config_type: type, value: Any, where: str) -> Any:
    """One sensor's configuration of type ``config_type`` from a mapping (or None)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ValueError(f"[{where}] must be a table of settings, got {value!r}")
    settings = dict(value)
    if not settings.pop("enabled", True):
        return None
    defaults = {f.name: f.default for f in fields(config_type)}
    unknown = set(settings) - set(defaults)
    if unknown:
        raise ValueError(f"[{where}] unknown keys: {sorted(unknown)}")
    for key, item in settings.items():
        settings[key] = _setting(defaults[key], item, f"{where}.{key}")
    return config_type(**settings)


def _is_number(value: Any) -> bool:
    """A real number that is not a bool and not NaN (inf is allowed: tau = inf, a walk)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and value == value


def _setting(default: Any, value: Any, where: str) -> Any:
    """``value`` as the kind of ``default`` (float, int, bool, date, tuple of floats).

    ValueError naming ``where`` when it is of another kind, so that no sensor is built
    from a string or a list where it reads a number.
    """
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = _is_number(value)
        value = float(value) if ok else value
    elif isinstance(default, date):
        if isinstance(value, str):
            try:
                return date.fromisoformat(value)
            except ValueError:
                raise ValueError(
                    f"[{where}] expected an ISO date (YYYY-MM-DD), got {value!r}"
                ) from None
        ok = isinstance(value, date)
    elif isinstance(default, tuple):
        ok = isinstance(value, list | tuple) and len(value) == len(default)
        ok = ok and all(_is_number(v) for v in value)
        value = tuple(float(v) for v in value) if ok else value
    else:
        ok = True
    if not ok:
        kinds = {bool: "true or false", int: "an integer", float: "a number"}
        kind = (
            f"{len(default)} numbers"
            if isinstance(default, tuple)
            else kinds.get(type(default), type(default).__name__)
        )
        raise ValueError(f"[{where}] expected {kind}, got {json_input.shown(value)}")
    return value


def load_sensor_config(path: str | Path) -> SensorSuiteConfig:
    """A suite configuration from a ``.toml`` or ``.json`` file."""
    path = Path(path)
    if path.suffix not in (".toml", ".json"):
        raise ValueError(f"{path}: a sensor configuration is a .toml or .json file")
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text) if path.suffix == ".toml" else json_input.loads(text)
        if not isinstance(data, Mapping):
            raise ValueError("a sensor configuration is a table (a JSON object)")
        return SensorSuiteConfig.from_mapping(data)
    except (OSError, ValueError, TypeError, RecursionError) as error:  # (tomllib recurses)
        raise ValueError(f"{path}: {error}") from error


class SensorSuite:
    """The aircraft's sensors, sampled together on simulated time."""

    def __init__(
        self,
        config: SensorSuiteConfig | None = None,
        *,
        field_ned_gauss: FieldModel | None = None,
    ) -> None:
        """Sensors of ``config``; ``field_ned_gauss`` replaces the WMM (e.g. in tests)."""
        self.config = config or SensorSuiteConfig()
        self._field_model = field_ned_gauss
        self._build()

    def _build(self) -> None:
        """Create every configured sensor from the seed."""
        c = self.config
        seed, scale = c.seed, c.noise_scale
        self.accelerometer = (
            Accelerometer(c.accelerometer, seed, noise_scale=scale) if c.accelerometer else None
        )
        self.gyroscope = Gyroscope(c.gyroscope, seed, noise_scale=scale) if c.gyroscope else None
        self.magnetometer = (
            Magnetometer(c.magnetometer, seed, noise_scale=scale, field_ned_gauss=self._field_model)
            if c.magnetometer
            else None
        )
        self.barometer = Barometer(c.barometer, seed, noise_scale=scale) if c.barometer else None
        self.airspeed = AirspeedSensor(c.airspeed, seed, noise_scale=scale) if c.airspeed else None
        self.gps = Gps(c.gps, seed, noise_scale=scale) if c.gps else None
        candidates: tuple[Sensor[Any] | None, ...] = (
            self.accelerometer,
            self.gyroscope,
            self.magnetometer,
            self.barometer,
            self.airspeed,
            self.gps,
        )
        self.sensors: dict[str, Sensor[Any]] = {s.name: s for s in candidates if s is not None}
        self._order = tuple(self.sensors.values())
        # sample() does each sensor's update() for it: one time check for all, the truth
        # appended to the delay lines, and a sensor's work only when a reading is due
        self._last_time_s = -math.inf
        self._delay_lines = tuple(s._delay for s in self._order if s._delay is not None)

    def __getitem__(self, name: str) -> Sensor[Any]:
        """The sensor called ``name`` or its short name (KeyError if not configured)."""
        return self.sensors[SENSOR_ALIASES.get(name, name)]

    def sample(self, truth: Truth) -> list[Reading]:
        """The readings due at ``truth.time_s`` [s], in the suite's fixed order.

        The readings of calling every sensor's ``update(truth)`` (which refuses time
        going back), for less: most sensors at most steps have nothing due.
        """
        t = truth.time_s
        if t < self._last_time_s and self._order:
            first = self._order[0]
            raise ValueError(
                f"{first.name}: time went back from {self._last_time_s} s to {t} s; "
                "reset the sensors"
            )
        self._last_time_s = t
        for line in self._delay_lines:
            line.push(t, truth)
        readings = []
        for sensor in self._order:
            if not t < sensor._next_due_s:  # (as update decides: a reading is due)
                reading = sensor._take(truth, t)
                if reading is not None:
                    readings.append(reading)
        return readings

    def inject(self, name: str, fault: Fault) -> None:
        """Give sensor ``name`` a fault."""
        self[name].inject(fault)

    def clear_faults(self, name: str | None = None, kind: FaultKind | None = None) -> None:
        """Remove the faults of sensor ``name`` (default: all), or only those of ``kind``."""
        sensors = self.sensors.values() if name is None else (self[name],)
        for sensor in sensors:
            sensor.clear_faults(kind)

    def reset(self) -> None:
        """Start again from the seed (time may restart); faults are removed."""
        self._build()
