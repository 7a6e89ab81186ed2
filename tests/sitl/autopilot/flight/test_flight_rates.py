"""The multi-rate loop: physics at 250 Hz, the autopilot at its loop rate, navigation at 10 Hz.

World.advance (a batch of physics steps with held controls) against World.step (one
step at a time): the same states, fault times, contact events and crash, bit for
bit; its IMU reading is the interval's mean. FlightLoop.step (one physics step) and
FlightLoop.step_update (a batch to the next update) fly the same flight bit for bit;
the controls change at the loop rate only, the L1 guidance at the navigation rate.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from sitl.autopilot.flight.log import C_AILERON, C_T
from sitl.autopilot.flight.loop import FlightLoop, steps_per_update
from sitl.autopilot.mission.executor import MissionItem
from sitl.autopilot.param_table import ParamTable
from sitl.autopilot.params import C172_PARAMS
from sitl.environment.conditions import Environment
from sitl.geodesy import LocalFrame
from sitl.model.state import Controls
from sitl.profile.aircraft import load_aircraft
from sitl.sensors import AccelReading, GyroReading, SensorSuiteConfig
from sitl.sim.faults import ScheduledFault
from sitl.sim.simulation import SITL_DT_S, CrashError
from sitl.sim.trim import trim
from sitl.sim.world import World, WorldConfig

C172 = load_aircraft("c172")
HOME = LocalFrame(35.1452, -106.7953, 1779.0)  # KAEG
CONTROLS = Controls(aileron=0.1, elevator=0.02, rudder=0.01, throttle=0.8)


def air_config(height_m: float = 300.0, **changes) -> WorldConfig:
    cruise = trim(
        C172,
        Environment(),
        alt_m=HOME.alt_msl_m + height_m,
        airspeed_mps=50.0,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    return WorldConfig(
        aircraft=C172,
        environment=Environment(ground_alt_m=HOME.alt_msl_m),
        start=cruise.state,
        seed=5,
        **changes,
    )


# faults between the batches' ends (75.5, 126.25 and 201 steps of 4 ms)
FAULTS = tuple(
    ScheduledFault.parse(f) for f in ("wind=8/300@0.302", "engine@0.505", "gps-loss@0.804")
)


@pytest.mark.parametrize("turbulence", [None, "moderate"])
def test_advance_flies_the_states_and_fault_times_of_step_bit_for_bit(turbulence):
    config = air_config(faults=FAULTS, turbulence=turbulence)
    by_step, batched = World(config), World(config)
    for _ in range(250):
        by_step.step(CONTROLS)
    for _ in range(50):
        batched.advance(CONTROLS, 5)
    assert batched.simulation.steps == by_step.simulation.steps == 250
    assert batched.simulation.state_array.tobytes() == by_step.simulation.state_array.tobytes()
    assert [(e.time_s, e.message) for e in batched.events] == [
        (e.time_s, e.message) for e in by_step.events
    ]
    assert [e.time_s for e in batched.events] == pytest.approx([0.304, 0.508, 0.804])


def crash_world() -> World:
    """Nose down with the engine idle from 15 m: a touchdown that is a crash."""
    return World(air_config(15.0, sensors=None))


def test_a_crash_in_a_batch_has_the_time_of_its_step():
    dive = Controls(elevator=-1.0)
    by_step, batched = crash_world(), crash_world()
    with pytest.raises(CrashError) as stepped:
        for _ in range(5000):
            by_step.step(dive)
    with pytest.raises(CrashError) as in_batches:
        for _ in range(1000):
            batched.advance(dive, 7)
    assert in_batches.value.time_s == stepped.value.time_s
    assert [(e.time_s, e.kind) for e in batched.events] == [
        (e.time_s, e.kind) for e in by_step.events
    ]
    assert batched.events[-1].kind == "crash"
    assert batched.simulation.state_array.tobytes() == by_step.simulation.state_array.tobytes()


def trapezoid_mean(samples: list[tuple[float, float, float]]) -> np.ndarray:
    a = np.array(samples)
    return 0.5 * (a[1:] + a[:-1]).mean(axis=0)


def test_the_imu_reading_of_a_batch_is_the_mean_over_its_interval():
    exact = SensorSuiteConfig(noise_scale=0.0)  # no noise, no bias: the truth's numbers
    world, reference = World(air_config(sensors=exact)), World(air_config(sensors=None))
    world.advance(CONTROLS, 5)  # (the start's truth has no controls applied yet)
    reference.advance(CONTROLS, 5)
    for _ in range(20):
        truths = [reference.simulation.truth()]
        for _ in range(5):
            reference.step(CONTROLS)
            truths.append(reference.simulation.truth())
        readings = world.advance(CONTROLS, 5)
        gyro = next(r for r in readings if isinstance(r, GyroReading))
        accel = next(r for r in readings if isinstance(r, AccelReading))
        assert gyro.time_s == accel.time_s == truths[-1].time_s
        rates = trapezoid_mean([t.angular_rate_body_radps for t in truths])
        force = trapezoid_mean([t.specific_force_body_mps2 for t in truths])
        np.testing.assert_allclose(gyro.angular_rate_body_radps, rates, rtol=0, atol=1e-12)
        # the exact velocity change against a trapezoid of the forces: measured 3e-4
        np.testing.assert_allclose(accel.specific_force_body_mps2, force, rtol=0, atol=2e-3)
    # between samplings nothing is read; a reading then stands for both batches
    assert world.advance(CONTROLS, 3, sample=False) == []
    assert len([r for r in world.advance(CONTROLS, 2) if isinstance(r, GyroReading)]) == 1


def square() -> list[MissionItem]:
    return [
        MissionItem.waypoint(*HOME.to_geodetic(n, e), 300.0)
        for n, e in ((1500.0, 0.0), (1500.0, 1500.0), (0.0, 1500.0))
    ]


def loop(record_every: int = 10) -> FlightLoop:
    config = air_config(steady_wind=replace(air_config().steady_wind, speed_mps=5.0))
    return FlightLoop(config, square(), home=HOME, record_every=record_every)


@pytest.mark.parametrize("record_every", [10, 3])
def test_step_and_step_update_fly_the_same_flight_bit_for_bit(record_every):
    one, batched = loop(record_every), loop(record_every)
    steps = round(12.0 / SITL_DT_S)
    for _ in range(steps):
        assert one.step()
    calls = 0
    while batched.steps < steps:
        assert batched.step_update(steps - batched.steps)
        calls += 1
    assert batched.steps == steps
    assert calls <= steps / 2  # batches of up to 5 steps (split by the log rows)
    assert one.log().tobytes() == batched.log().tobytes()
    state = batched.world.simulation.state_array
    assert state.tobytes() == one.world.simulation.state_array.tobytes()


def test_the_controls_change_at_the_loop_rate_and_the_guidance_at_the_navigation_rate():
    flight = loop(record_every=1)
    guidance = []
    while flight.time_s < 6.0:
        assert flight.step()
        status = flight.autopilot.status
        if status is not None and (not guidance or status.guidance is not guidance[-1][1]):
            guidance.append((flight.autopilot.status.time_s, status.guidance))
    log = flight.log()
    active = log[log[:, 1] == 1.0]
    changed = active[1:][np.diff(active[:, C_AILERON]) != 0.0, C_T]
    steps = np.round(changed / SITL_DT_S).astype(int)
    assert len(steps) > 100 and np.all(steps % flight.steps_per_update == 0)  # 50 Hz
    times = np.array([t for t, _ in guidance])
    assert np.allclose(np.diff(times), 1.0 / C172_PARAMS.nav_rate_hz)  # 10 Hz
    assert len(times) == pytest.approx(5.0 * C172_PARAMS.nav_rate_hz, abs=1)


def test_the_loop_rate_must_divide_the_physics_rate_and_bound_the_navigation_rate():
    assert steps_per_update(C172_PARAMS, SITL_DT_S) == 5
    assert steps_per_update(replace(C172_PARAMS, loop_rate_hz=250.0), SITL_DT_S) == 1
    with pytest.raises(ValueError, match="SCHED_LOOP_RATE"):
        steps_per_update(replace(C172_PARAMS, loop_rate_hz=60.0), SITL_DT_S)
    with pytest.raises(ValueError, match="nav_rate_hz"):
        replace(C172_PARAMS, nav_rate_hz=100.0)
    table = ParamTable(C172_PARAMS)
    assert table.value("SCHED_LOOP_RATE") == 50.0 and table.value("SCHED_NAV_RATE") == 10.0
    assert table.set("SCHED_LOOP_RATE", 125.0).params.loop_rate_hz == 125.0
    with pytest.raises(ValueError, match="SCHED_NAV_RATE"):
        table.set("SCHED_NAV_RATE", 200.0)


def test_the_imu_is_read_at_the_loop_rate_unless_every_step_is_sampled():
    imu = FlightLoop(air_config(), square(), home=HOME).world.config.sensors
    assert imu.accelerometer.rate_hz == imu.gyroscope.rate_hz == C172_PARAMS.loop_rate_hz
    every = FlightLoop(air_config(), square(), home=HOME, sample_every_step=True)
    assert every.world.config.sensors.gyroscope.rate_hz == 1.0 / SITL_DT_S
    assert math.isclose(every.update_dt_s, 5 * SITL_DT_S)
