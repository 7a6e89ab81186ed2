"""Short flights of the c172 in the autopilot's other modes, on ground truth."""

import math

import numpy as np
import pytest

from sitl.autopilot.autopilot import Autopilot
from sitl.autopilot.estimator import Estimate
from sitl.autopilot.modes import Mode, PilotInput
from sitl.autopilot.params import C172_PARAMS
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.simulation import SITL_DT_S
from sitl.sim.trim import trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
HOME = LocalFrame(35.0844, -106.6504, 0.0)  # no ground: an air start over the datum


def fly(pilot: Autopilot, start_alt_m: float, seconds: float):
    cruise = trim(
        C172,
        Environment(),
        alt_m=start_alt_m,
        airspeed_mps=50.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    world = World(
        WorldConfig(aircraft=C172, environment=Environment(), start=cruise.state, sensors=None)
    )
    rows = []
    for _ in range(round(seconds / SITL_DT_S)):
        estimate = Estimate.from_truth(world.simulation.truth())
        world.step(pilot.update(estimate, SITL_DT_S))
        rows.append((estimate.time_s, estimate.alt_msl_m, estimate.roll_rad, int(pilot.mode)))
    return np.array(rows)


def test_takeoff_climbs_to_its_altitude_then_loiters():
    pilot = Autopilot(C172_PARAMS, (), HOME, mode=Mode.TAKEOFF, takeoff_alt_rel_m=1100.0)
    log = fly(pilot, 1000.0, 90.0)
    switch = [e for e in pilot.events if e.kind == "mode" and "TAKEOFF -> LOITER" in e.message]
    assert len(switch) == 1
    climb_s = switch[0].time_s
    assert 20.0 < climb_s < 60.0  # 100 m at up to 4 m/s
    after = log[log[:, 0] > climb_s + 20.0]
    assert np.abs(after[:, 1] - 1100.0).max() < 10.0
    assert after[-1, 3] == Mode.LOITER


def test_fbwa_holds_the_bank_the_stick_asks():
    pilot = Autopilot(C172_PARAMS, (), HOME, mode=Mode.FBWA)
    pilot.pilot = PilotInput(roll=0.5)  # half of the 40 deg bank limit
    log = fly(pilot, 1000.0, 20.0)
    bank = log[log[:, 0] > 10.0, 2]
    assert np.degrees(bank).mean() == pytest.approx(20.0, abs=1.0)
    assert math.degrees(np.ptp(bank)) < 1.0
