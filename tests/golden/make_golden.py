"""Regenerate the golden recording: ``python tests/golden/make_golden.py``.

The golden tlog is a fixture: a recorded flight that ``sitl replay --check``
replays in CI (tests/bridge/recording/test_replay.py), so that any change in the physics (the
model, a profile's numbers, the integrator, wind or turbulence) shows up as a
failed replay with its deviation. Regenerate it only when the physics is meant
to change, and say so in the commit.

The flight: the c172 trimmed at 44 m/s, 300 m above Albuquerque Double Eagle II
(KAEG), a steady wind of 5 m/s from 270 deg with light Dryden turbulence (seed 7),
a scheduled wind change (8 m/s from 300 deg at 40 s) and an injected one (a ground
station's, 6 m/s from 250 deg at 60 s), flown for 80 s by the built-in autopilot
on truth along an L of two 1.5 km legs. RK4 at dt = 20 ms (50 Hz, to keep the file
small: about 0.35 MB), truth at 10 Hz, float32-rounded controls (so the record is
exact), a fixed epoch (2026-01-01T00:00:00Z) so the same code gives the same bytes.
tests/golden/c172_circuit.toml holds the expected outcome.
"""

import sys
from pathlib import Path

from bridge.recording.recorder import TlogRecorder
from sitl.autopilot.flight.loop import FlightLoop
from sitl.autopilot.mission.executor import MissionItem
from sitl.environment.conditions import Environment
from sitl.environment.wind import SteadyWind
from sitl.geodesy import LocalFrame
from sitl.profile.aircraft import load_aircraft
from sitl.sim.faults import ScheduledFault
from sitl.sim.simulation import SimulationConfig
from sitl.sim.trim import trim
from sitl.sim.world import WorldConfig

GOLDEN = Path(__file__).with_name("c172_circuit.tlog")
EPOCH_US = 1_767_225_600_000_000  # 2026-01-01T00:00:00Z
FIELD_M = 1779.0  # KAEG elevation [m MSL]
HOME = LocalFrame(35.1452, -106.7953, FIELD_M)
HEIGHT_M = 300.0
AIRSPEED_MPS = 44.0
LEG_M = 1500.0
DT_S = 0.02
DURATION_S = 80.0
TRUTH_RATE_HZ = 10.0
SEED = 7
INJECTED_WIND_AT_S = 60.0
INJECTED_WIND = (6.0, 250.0)  # m/s, deg from


def golden_loop() -> FlightLoop:
    """The golden flight's loop, controls rounded to float32 as the runner flies them."""
    aircraft = load_aircraft("c172")
    cruise = trim(
        aircraft,
        Environment(),
        alt_m=FIELD_M + HEIGHT_M,
        airspeed_mps=AIRSPEED_MPS,
        lat_deg=HOME.lat_deg,
        lon_deg=HOME.lon_deg,
    )
    config = WorldConfig(
        aircraft=aircraft,
        environment=Environment(),  # no ground: an air start (RK4 holds gear at <= 10 ms only)
        start=cruise.state,
        simulation=SimulationConfig(dt_s=DT_S, integrator="rk4"),
        steady_wind=SteadyWind(5.0, 270.0),
        turbulence="light",
        faults=(ScheduledFault("wind", 40.0, (8.0, 300.0)),),
        sensors=None,
        seed=SEED,
    )
    mission = [
        MissionItem.waypoint(*HOME.to_geodetic(LEG_M, 0.0), HEIGHT_M),
        MissionItem.waypoint(*HOME.to_geodetic(LEG_M, LEG_M), HEIGHT_M),
        MissionItem.waypoint(*HOME.to_geodetic(0.0, LEG_M), HEIGHT_M),
    ]
    loop = FlightLoop(
        config,
        mission,
        use_truth=True,
        home=HOME,
        initial_controls=cruise.controls,
        float32_controls=True,
    )
    return loop


def record_golden(path: Path = GOLDEN) -> TlogRecorder:
    """Fly the golden flight and record it to ``path``; the (closed) recorder."""
    loop = golden_loop()
    recorder = TlogRecorder(path, loop, epoch_us=EPOCH_US, truth_rate_hz=TRUTH_RATE_HZ)
    try:
        for _ in range(round(DURATION_S / DT_S)):
            if abs(loop.time_s - INJECTED_WIND_AT_S) < DT_S / 2:
                loop.world.set_wind(*INJECTED_WIND)  # as a ground station's command
            if not loop.step():
                raise RuntimeError(f"the golden flight ended early: {loop.error}")
            recorder.after_step(loop)
    finally:
        recorder.close()
    return recorder


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN
    rec = record_golden(out)
    print(f"{out}: {rec.bytes_written} bytes, {rec.steps} steps")
