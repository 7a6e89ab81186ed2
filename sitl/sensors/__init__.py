"""Sensor models: each reads a ``sitl.model.truth.Truth`` snapshot, never the simulator.

One file per sensor (imu, barometer, airspeed, gps, magnetometer) on the ``Sensor``
base (``sensor``: the schedule on simulated time), which shares the seeded error
processes (``noise``), the latency line (``delay``) and the faults (``faults``), and
``SensorSuite`` (``suite``) that owns them all with one seed. Readings are frozen
dataclasses in SI units and the frames their field names give; MAVLink units are
the bridge's business.
"""

from sitl.sensors.airspeed import AirspeedConfig, AirspeedReading, AirspeedSensor
from sitl.sensors.barometer import Barometer, BarometerConfig, BaroReading
from sitl.sensors.faults import Fault, FaultKind
from sitl.sensors.gps import Gps, GpsConfig, GpsFixType, GpsReading
from sitl.sensors.imu import (
    Accelerometer,
    AccelerometerConfig,
    AccelReading,
    GyroReading,
    Gyroscope,
    GyroscopeConfig,
)
from sitl.sensors.magnetometer import Magnetometer, MagnetometerConfig, MagReading
from sitl.sensors.noise import NoiseChannel, NoiseSpec
from sitl.sensors.sensor import Sensor
from sitl.sensors.suite import (
    SENSOR_ALIASES,
    SENSOR_NAMES,
    Reading,
    SensorSuite,
    SensorSuiteConfig,
    load_sensor_config,
)

__all__ = [
    "SENSOR_ALIASES",
    "SENSOR_NAMES",
    "AccelReading",
    "Accelerometer",
    "AccelerometerConfig",
    "AirspeedConfig",
    "AirspeedReading",
    "AirspeedSensor",
    "BaroReading",
    "Barometer",
    "BarometerConfig",
    "Fault",
    "FaultKind",
    "Gps",
    "GpsConfig",
    "GpsFixType",
    "GpsReading",
    "GyroReading",
    "Gyroscope",
    "GyroscopeConfig",
    "MagReading",
    "Magnetometer",
    "MagnetometerConfig",
    "NoiseChannel",
    "NoiseSpec",
    "Reading",
    "Sensor",
    "SensorSuite",
    "SensorSuiteConfig",
    "load_sensor_config",
]
