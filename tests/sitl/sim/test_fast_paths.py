"""The shortcuts taken for speed give what the long way gives, to the bit.

- ``Simulation.truth()`` is built once per state and rebuilt after a step, a wind or
  an environment change;
- the World sets a steady wind once, and again after every fault (a wind change, an
  engine failure that repacks the environment);
- the sensor suite takes readings only from the sensors that have one due
  (``Sensor._take``): the readings are those of calling ``update`` on every sensor
  at every step;
- the estimator's compiled Mahony step and the same code run as plain Python
  (``NUMBA_DISABLE_JIT=1``) agree to the last bit.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from sitl.environment.conditions import Environment
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import SensorSuite, SensorSuiteConfig
from sitl.sim.faults import ScheduledFault
from sitl.sim.simulation import Simulation
from sitl.sim.trim import trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
ALT_M = 2600.0
CRUISE = trim(C172, Environment(), alt_m=ALT_M, airspeed_mps=50.0, lat_deg=35.08, lon_deg=-106.65)


def test_truth_is_built_once_per_state_and_again_after_changes():
    sim = Simulation(C172, Environment(), CRUISE.state)
    first = sim.truth()
    assert sim.truth() is first
    sim.set_wind((3.0, -4.0, 0.0))
    windy = sim.truth()
    assert windy is not first and windy.wind_ned_mps == (3.0, -4.0, 0.0)
    assert windy.true_airspeed_mps != first.true_airspeed_mps
    sim.step(CRUISE.controls)
    stepped = sim.truth()
    assert stepped is not windy and stepped.time_s == sim.time_s > 0.0
    sim.set_environment(Environment(wind_ned_mps=(0.0, 0.0, 0.0)))
    assert sim.truth() is not stepped and sim.truth().wind_ned_mps == (0.0, 0.0, 0.0)


def test_a_steady_wind_is_set_again_after_every_fault():
    faults = (
        ScheduledFault("wind", 0.4, (10.0, 270.0)),  # from the west: blowing east
        ScheduledFault("engine", 0.8, ()),  # repacks the environment: the wind must stay
    )
    world = World(
        WorldConfig(
            aircraft=C172, environment=Environment(), start=CRUISE.state, faults=faults, seed=3
        )
    )
    winds = []
    for _ in range(300):
        world.step(CRUISE.controls)
        winds.append(world.simulation.truth().wind_ned_mps)
    assert winds[0] == (0.0, 0.0, 0.0)
    east = [w[1] for w in winds]
    assert east[150] > 9.99 and east[-1] == east[150]  # after both faults: from the west
    assert world.simulation.environment.engine_failed


def test_idle_sensors_give_the_readings_of_updating_every_sensor():
    config = SensorSuiteConfig(seed=5)
    fast, slow = SensorSuite(config), SensorSuite(config)
    sim = Simulation(C172, Environment(), CRUISE.state)
    for _ in range(600):  # 2.4 s: every sensor several times, the GPS through its latency
        sim.step(CRUISE.controls)
        truth = sim.truth()
        expected = [r for s in slow.sensors.values() if (r := s.update(truth)) is not None]
        assert fast.sample(truth) == expected


PROGRAM = """
import json, math
from sitl.autopilot.estimator import Estimator
from sitl.sensors import AccelReading, GyroReading, MagReading
est = Estimator()
out = []
for k in range(2000):
    t = k * 0.004
    turn = math.sin(0.01 * k)
    est.update(AccelReading(t, (0.3 * turn, 2.0 * turn, -9.7 - 0.5 * turn * turn)))
    if k % 5 == 0:
        est.update(MagReading(t, (0.22 + 0.01 * turn, 0.05 * turn, 0.41)))
    est.update(GyroReading(t, (0.05 * turn, 0.01, 0.1 * turn)))
    e = est.estimate()
    out.append([*e.quaternion, *e.rates_body_radps, *est._bias])
print(json.dumps(out))
"""


def _estimates(disable_jit: bool) -> np.ndarray:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
    out = subprocess.run(
        [sys.executable, "-c", PROGRAM], env=env, capture_output=True, text=True, check=True
    )
    return np.array(json.loads(out.stdout))


@pytest.mark.build
def test_compiled_and_interpreted_mahony_agree_bit_for_bit():
    compiled, interpreted = _estimates(False), _estimates(True)
    assert compiled.shape == (2000, 10)
    assert np.any(compiled[-1, 7:] != 0.0)  # the bias was learnt along the way
    assert compiled.tobytes() == interpreted.tobytes()
