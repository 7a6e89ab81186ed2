"""The environment issue end to end: the World's sensors on the runway and in a turn,
the magnetometer against the WMM, failures injected on time, seeds that fix the flight."""

import math
from dataclasses import replace

import numpy as np
import pytest

from sitl.environment import atmosphere, magnetic
from sitl.environment.conditions import Environment
from sitl.model.outputs import O_AIRSPEED, O_ROLL
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import (
    AccelReading,
    BaroReading,
    GpsReading,
    GyroReading,
    MagReading,
    SensorSuiteConfig,
)
from sitl.sim.faults import ScheduledFault
from sitl.sim.resting import resting_state
from sitl.sim.simulation import SITL_DT_S
from sitl.sim.trim import steady_engine, trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
KAEG = {"lat_deg": 35.1452, "lon_deg": -106.7953}  # Double Eagle II, Albuquerque
KAEG_ELEVATION_M = 1779.0  # 5837 ft


def by_type(readings, kind):
    return [r for r in readings if isinstance(r, kind)]


def run(world: World, controls, seconds: float):
    readings = []
    for _ in range(round(seconds / SITL_DT_S)):
        readings += world.step(controls(world) if callable(controls) else controls)
    return readings


@pytest.fixture(scope="module")
def parked():
    env = Environment(ground_alt_m=KAEG_ELEVATION_M)
    rest = resting_state(C172, env, heading_deg=40.0, **KAEG)
    idle = steady_engine(C172, env, rest, Controls())
    world = World(WorldConfig(aircraft=C172, environment=env, start=idle, seed=7))
    readings = run(world, Controls(brake=1.0), 60.0)
    return world, idle, readings


def test_at_rest_on_the_runway_for_60_s(parked):
    world, start, readings = parked
    pitch = start.euler_rad[1]
    g = 9.7966  # normal gravity at 35 deg N, 1.8 km (sitl.model.navigator)
    accel = np.array([r.specific_force_body_mps2 for r in by_type(readings, AccelReading)])
    assert len(accel) == 250 * 60
    # the specific force, rotated to the level frame, is (0, 0, -g) within the noise
    c, s = math.cos(pitch), math.sin(pitch)
    level = np.column_stack([accel[:, 0] * c + accel[:, 2] * s, accel[:, 1],
                             -accel[:, 0] * s + accel[:, 2] * c])  # fmt: skip
    np.testing.assert_allclose(level.mean(axis=0), [0.0, 0.0, -g], atol=0.2)  # turn-on bias
    assert level[:, 2].std() < 0.1
    gyro = np.array([r.angular_rate_body_radps for r in by_type(readings, GyroReading)])
    assert np.abs(gyro.mean(axis=0)).max() < math.radians(1.5)  # bias only
    assert gyro.std(axis=0).max() < 0.01
    # the barometer reads ISA at the field (the sensor sits at the CG, 1.2 m up)
    baro = np.array([r.pressure_pa for r in by_type(readings, BaroReading)])
    _, isa_pa, _ = atmosphere.isa(KAEG_ELEVATION_M + 1.23)
    assert baro.mean() == pytest.approx(isa_pa, abs=30.0)
    # the GPS reads the field's position within its errors, with a fix
    fixes = by_type(readings, GpsReading)
    assert len(fixes) == pytest.approx(10 * 60, abs=1)
    assert all(f.fix_type >= 3 and f.satellites_visible >= 6 for f in fixes)
    north_m = [(f.lat_deg - KAEG["lat_deg"]) * 111_000 for f in fixes]
    east_m = [(f.lon_deg - KAEG["lon_deg"]) * 111_000 * math.cos(math.radians(35.1)) for f in fixes]
    assert max(map(abs, north_m)) < 8.0 and max(map(abs, east_m)) < 8.0
    assert np.mean([f.alt_msl_m for f in fixes]) == pytest.approx(KAEG_ELEVATION_M + 1.2, abs=6.0)
    # and the aircraft did not move
    assert math.hypot(world.simulation.state.north_m, world.simulation.state.east_m) < 0.1
    assert world.events == []


class TurnPilot:
    """Holds a bank by aileron, the ball centred by rudder (with integral action on the
    lateral specific force), altitude by elevator and airspeed by throttle: a test
    pilot in code, gains picked for the c172 at 50 m/s."""

    def __init__(self, bank_rad: float, trimmed: Controls) -> None:
        self.bank, self.trimmed = bank_rad, trimmed
        self.rudder = 0.0

    def __call__(self, w: World) -> Controls:
        s, o = w.simulation.state, w.simulation.outputs()
        ball = w.simulation.truth().specific_force_body_mps2[1]
        climb = -s.velocity_ned_mps[2]
        self.rudder -= 0.2 * ball * SITL_DT_S
        load = 1.0 / math.cos(min(abs(o[O_ROLL]), 1.2)) - 1.0  # extra lift to hold a turn
        return Controls(
            aileron=2.0 * (self.bank - o[O_ROLL]) - 0.5 * s.p_radps,
            rudder=self.rudder - 0.05 * ball,
            elevator=self.trimmed.elevator
            + 0.02 * (1000.0 - s.alt_m)
            - 0.05 * climb
            + 0.45 * load
            - 0.5 * s.q_radps,
            throttle=min(1.0, self.trimmed.throttle + 0.05 * (50.0 - o[O_AIRSPEED])),
        )


def coordinated_turn(bank_deg: float):
    """Fly into a steady level coordinated turn; returns the world and 5 s of readings."""
    env = Environment()
    cruise = trim(C172, env, alt_m=1000.0, airspeed_mps=50.0, **KAEG)
    world = World(WorldConfig(aircraft=C172, environment=env, start=cruise.state,
                              sensors=replace(SensorSuiteConfig(), noise_scale=0.0)))  # fmt: skip
    pilot = TurnPilot(math.radians(bank_deg), cruise.controls)
    run(world, pilot, 90.0)
    readings = run(world, pilot, 5.0)
    return world, readings


@pytest.mark.parametrize("bank_deg", [30.0, 45.0])
def test_a_coordinated_level_turn_pulls_g_over_cos_bank(bank_deg):
    world, readings = coordinated_turn(bank_deg)
    bank = world.simulation.outputs()[O_ROLL]  # the pilot holds it within a few degrees
    assert math.degrees(bank) == pytest.approx(bank_deg, abs=3.0)
    assert abs(world.simulation.state.velocity_ned_mps[2]) < 0.1  # level
    accel = np.array([r.specific_force_body_mps2 for r in by_type(readings, AccelReading)])
    g = 9.7966  # normal gravity at 35 deg N, 1 km
    assert accel[:, 2].mean() == pytest.approx(-g / math.cos(bank), rel=0.01)
    assert abs(accel[:, 1].mean()) < 0.01  # the ball is centred


@pytest.mark.parametrize(
    ("place", "lat_deg", "lon_deg"),
    [("Albuquerque", 35.0844, -106.6504), ("Sydney", -33.8688, 151.2093)],
)
def test_magnetic_heading_is_true_heading_minus_declination(place, lat_deg, lon_deg):
    env = Environment()
    for heading in (0.0, 90.0, 225.0):
        cruise = trim(C172, env, alt_m=1000.0, airspeed_mps=50.0, lat_deg=lat_deg,
                      lon_deg=lon_deg, heading_deg=heading)  # fmt: skip
        config = replace(SensorSuiteConfig(), noise_scale=0.0)
        world = World(WorldConfig(aircraft=C172, environment=env, start=cruise.state,
                                  sensors=config))  # fmt: skip
        mags = by_type(run(world, cruise.controls, 0.1), MagReading)
        bx, by, bz = mags[-1].field_body_gauss
        _, pitch, yaw = world.simulation.state.euler_rad
        # level the body field (pitch only: wings level) and take the heading
        hx = bx * math.cos(pitch) + bz * math.sin(pitch)
        magnetic_heading = math.degrees(math.atan2(-by, hx))
        declination = magnetic.declination_deg(lat_deg, lon_deg, 1000.0, 2026.414)
        expected = math.degrees(yaw) - declination
        error = (magnetic_heading - expected + 180.0) % 360.0 - 180.0
        assert abs(error) < 0.1, (place, heading)
    assert abs(declination) > 5.0  # both places have a real declination (east at both)


def test_failures_happen_on_time():
    env = Environment()
    cruise = trim(C172, env, alt_m=1000.0, airspeed_mps=50.0, **KAEG)
    faults = tuple(ScheduledFault.parse(f) for f in ("gps-loss@2", "gps-restore@4", "engine@5",
                                                      "baro-stuck@1", "wind=10/270@3"))  # fmt: skip
    world = World(WorldConfig(aircraft=C172, environment=env, start=cruise.state, faults=faults))
    readings = run(world, cruise.controls, 10.0)
    fixes = by_type(readings, GpsReading)
    lost = [f.time_s for f in fixes if f.fix_type < 3]
    assert min(lost) == pytest.approx(2.0) and max(lost) < 4.0 - 1e-9
    assert all(f.fix_type >= 3 for f in fixes if f.time_s >= 4.0)
    baro = [r.pressure_pa for r in by_type(readings, BaroReading) if r.time_s > 1.0]
    assert len(set(baro)) == 1  # stuck
    assert world.simulation.environment.engine_failed
    assert world.simulation.state.prop_speed_radps < cruise.state.prop_speed_radps
    assert world.simulation.state.velocity_ned_mps[2] > 1.0  # no power: descending
    wind = world.simulation._e[2:5]
    np.testing.assert_allclose(wind, [0.0, 10.0, 0.0], atol=1e-9)
    assert [e.message for e in world.events if e.kind == "fault"][:2] == [
        "fault baro-stuck injected", "fault gps-loss injected"]  # fmt: skip


def fly_turbulent(seed: int):
    env = Environment()
    cruise = trim(C172, env, alt_m=300.0, airspeed_mps=50.0, **KAEG)
    config = WorldConfig(aircraft=C172, environment=env, start=cruise.state, seed=seed,
                         turbulence="moderate")  # fmt: skip
    world = World(config)
    readings = run(world, cruise.controls, 3.0)
    return world.simulation.state_array, readings


def test_the_same_seed_gives_the_same_flight_and_sensors_bit_for_bit():
    x1, r1 = fly_turbulent(11)
    x2, r2 = fly_turbulent(11)
    x3, r3 = fly_turbulent(12)
    assert x1.tobytes() == x2.tobytes()
    assert r1 == r2
    assert x1.tobytes() != x3.tobytes()
    assert r1 != r3
